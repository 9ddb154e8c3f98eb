"""
From finite-element models to DISCUS appendages (ROS-free, no rclpy).

One idea per module:

* :mod:`~discus_ros.fe.readers` -- matrices (.mtx, .npz), grid tables (CSV),
  NASTRAN OP4 and bulk data (pyyeti, imported lazily: the extra ``fe``);
* :mod:`~discus_ros.fe.units` -- FE unit systems and their conversion to SI;
* :mod:`~discus_ros.fe.rigid` -- rigid-body vectors about the mount in each
  grid's output frame, the rigid (RBE2) tie and its residual stiffness;
* :mod:`~discus_ros.fe.eigen` -- the clamped eigenproblem (dense, or sparse
  shift-invert) with its Sturm and pivot checks;
* :mod:`~discus_ros.fe.labels` -- bending / twisting / axial labels;
* :mod:`~discus_ros.fe.reduction` -- full matrices or a Craig-Bampton model
  to the cantilever description (participation, rigid mass, shapes);
* :mod:`~discus_ros.fe.checks` -- cbcheck-style checks of a component and of
  a whole station;
* :mod:`~discus_ros.fe.appendage` -- the appendage entry of the model file
  and the ``fe:`` model-file source.

The workflow and conventions are in docs/fe-import.md.
"""
