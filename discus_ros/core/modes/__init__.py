"""
Modal synthesis: the system matrices and the free-free modes.

``assembly`` builds M and K in the paper's coordinates (:class:`System`); ``solve`` finds
the modes (:func:`solve_modes`, :class:`ModalResult`) with ``dense`` (LAPACK),
``slicing`` (the sparse path: spectrum slicing and its checks), ``arrowhead`` (deflation,
Schur complements, compression) and ``lanczos`` (shift-invert Lanczos, Sturm counts);
``naming`` names each mode by where its energy lies; ``memory`` estimates what a solve
needs and refuses a station that does not fit; ``json_text`` writes a result's JSON
(``discus modes --json``, the modal server's get_modes) fast for a big station.
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'Arrowhead': 'arrowhead',
    'CONDITIONING_LIMIT': 'solve',
    'DENSE_LIMIT': 'dense',
    'EnergyTable': 'naming',
    'ModalResult': 'solve',
    'ModeDescription': 'naming',
    'RESIDUAL_LIMIT': 'slicing',
    'Shares': 'json_text',
    'SLICE_SIZE': 'slicing',
    'SPREAD_LIMIT': 'dense',
    'StructuredFailure': 'arrowhead',
    'System': 'assembly',
    'assemble': 'assembly',
    'check_memory': 'memory',
    'count_below': 'lanczos',
    'describe_modes': 'naming',
    'estimate_memory_bytes': 'memory',
    'interface_masses': 'solve',
    'mass_orthonormalise': 'dense',
    'solve_dense': 'dense',
    'solve_lanczos': 'lanczos',
    'solve_modes': 'solve',
    'solve_sparse': 'slicing',
    'stiffness_warnings': 'solve',
    'write_json': 'json_text',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
