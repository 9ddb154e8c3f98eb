"""
Calibration: a model's parameters fitted to target frequencies and shapes; the paper's tables.

``fit`` is :func:`calibrate` (pairing by description, order or MAC, the fit and its
report); ``targets`` reads a targets file; ``skylab_paper`` holds the DISCUS paper's
Tables 1 and 2 and the comparison with Table 2.
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'G0': 'skylab_paper',
    'Target': 'targets',
    'WITHIN_PERCENT': 'skylab_paper',
    'calibrate': 'fit',
    'compare_table2': 'skylab_paper',
    'format_report': 'fit',
    'load_paper': 'skylab_paper',
    'load_targets': 'targets',
    'mac_matrix': 'fit',
    'measured_map': 'fit',
    'pair_by_mac': 'fit',
    'summarise': 'skylab_paper',
    'targets_from_dict': 'targets',
    'write_model': 'fit',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
