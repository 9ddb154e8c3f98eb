"""
From finite-element models to DISCUS appendages (ROS-free, no rclpy).

One idea per module:

* :mod:`~discus_ros.core.fe.readers` -- matrices (.mtx, .npz), grid tables (CSV),
  NASTRAN OP4 and bulk data (pyyeti, imported lazily: the extra ``fe``);
* :mod:`~discus_ros.core.fe.units` -- FE unit systems and their conversion to SI;
* :mod:`~discus_ros.core.fe.rigid` -- rigid-body vectors about the mount in each
  grid's output frame, the rigid (RBE2) tie and its residual stiffness;
* :mod:`~discus_ros.core.fe.eigen` -- the clamped eigenproblem (dense, or sparse
  shift-invert) with its Sturm and pivot checks;
* :mod:`~discus_ros.core.fe.labels` -- bending / twisting / axial labels;
* :mod:`~discus_ros.core.fe.reduction` -- full matrices or a Craig-Bampton model
  to the cantilever description (participation, rigid mass, shapes);
* :mod:`~discus_ros.core.fe.recovery` -- the recovery matrices of a Craig-Bampton part: a
  displacement one (DTM) turned into node shapes, a load one (LTM) into named internal
  loads, each with its rigid-body check;
* :mod:`~discus_ros.core.fe.cbcheck` -- the checks of pyYeti's cbcheck on a
  Craig-Bampton form (determinacy, coordinates from the stiffness, rigid-body
  sets, grounding, free-free modes);
* :mod:`~discus_ros.core.fe.massprops` -- mass properties of a 6x6 rigid-body mass
  matrix and of a whole station (NASTRAN's GPWG);
* :mod:`~discus_ros.core.fe.plausibility` -- warnings of lengths, inertias and
  frequencies that do not fit the mass (unit slips);
* :mod:`~discus_ros.core.fe.checks` -- the component report built from them;
* :mod:`~discus_ros.core.fe.station_checks` -- the station's (``discus check MODEL``);
* :mod:`~discus_ros.core.fe.appendage` -- the appendage entry of the model file
  and the ``fe:`` model-file source.

The workflow and conventions are in docs/fe-import.md.
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'DENSE_MAX': 'eigen',
    'MAX_COORDINATE': 'readers',
    'MAX_GRID_ID': 'readers',
    'MISSING': 'units',
    'appendage_entry': 'appendage',
    'check_spec': 'appendage',
    'component_checks': 'checks',
    'expand_fe': 'appendage',
    'format_component': 'checks',
    'format_model': 'station_checks',
    'load_component': 'appendage',
    'model_checks': 'station_checks',
    'part_warnings': 'plausibility',
    'read_bytes_estimate': 'headers',
    'read_grid_table': 'readers',
    'read_matrix': 'readers',
    'read_op4': 'readers',
    'unit_system': 'units',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
