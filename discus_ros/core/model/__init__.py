"""
The station model: a model file read and checked into a :class:`Station`.

``parse`` reads a model file (:func:`load_model`, :func:`model_from_dict`); ``station``
holds the dataclasses (modules, interfaces, appendages, vehicles, load points); ``geometry``
the drawing geometry; ``beam`` expands ``beam:`` appendages into cantilever modes;
``parameters`` the named model parameters that calibration and campaigns change.
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'Appendage': 'station',
    'Articulation': 'station',
    'DOF_NAMES': 'parameters',
    'DampingSpec': 'station',
    'FORMAT_VERSION': 'parse',
    'Interface': 'station',
    'InternalLoad': 'station',
    'KINDS': 'parameters',
    'LoadPoint': 'station',
    'Node': 'station',
    'Parameter': 'parameters',
    'RigidModule': 'station',
    'Station': 'station',
    'apply_parameters': 'parameters',
    'coupling_interval': 'parameters',
    'expand_beam': 'beam',
    'hermite_basis': 'beam',
    'load_model': 'parse',
    'model_from_dict': 'parse',
    'parse_geometry': 'geometry',
    'resolve_parameters': 'parameters',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
