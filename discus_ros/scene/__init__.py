"""
Drawable scene of a station, undeformed or deformed by a generalised-coordinate vector.

No ROS and no matplotlib here: this package turns a station into bodies made
of points, triangles and polylines, all in the **primary module's frame** (the
``frame_id`` of every marker). :mod:`discus_ros.plotting` projects them into
three orthogonal views; :func:`marker_data` gives the same content in a form
ready for ``visualization_msgs/MarkerArray``.

One idea per module:

* :mod:`~discus_ros.scene.colors` -- the group colours;
* :mod:`~discus_ros.scene.meshes` -- cylinder, box and panel meshes of the
  drawing geometry (docs/model-format.md, "Geometry (drawing only)");
* :mod:`~discus_ros.scene.spine` -- an appendage's elastic field interpolated
  from its node shapes (cubic Hermite along a spine of nodes);
* :mod:`~discus_ros.scene.kinematics` -- :class:`Scene`: the bodies placed in
  the primary frame and moved linearly by ``q``;
* :mod:`~discus_ros.scene.markers` -- :func:`marker_data`, the marker specs;
* :mod:`~discus_ros.scene.visibility` -- :func:`visibility`: whether the drawing can show a
  motion (a twist about a drawn line, an appendage without nodes), and how to show it.
"""

from .colors import group_color, GROUP_COLORS
from .kinematics import Body, mode_vector, Scene
from .markers import marker_data, MarkerSpec
from .meshes import CYLINDER_SIDES, FLEX_SEGMENTS
from .spine import Spine
from .visibility import HiddenPart, Visibility, visibility

__all__ = ['Body', 'CYLINDER_SIDES', 'FLEX_SEGMENTS', 'GROUP_COLORS', 'HiddenPart', 'MarkerSpec',
           'Scene', 'Spine', 'Visibility', 'group_color', 'marker_data', 'mode_vector',
           'visibility']
