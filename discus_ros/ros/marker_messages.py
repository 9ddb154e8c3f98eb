"""
RViz markers as messages: the ROS-free marker specs of :mod:`discus_ros.scene` as a MarkerArray.

:func:`marker_array_message` turns the :class:`discus_ros.scene.MarkerSpec` list of
:func:`discus_ros.scene.marker_data` into a ``visualization_msgs/MarkerArray`` (action ADD,
lifetime 0 = forever, not frame-locked), optionally led by a ``DELETEALL`` marker
(:func:`delete_all_marker`) that clears what the display showed before.
"""

from geometry_msgs.msg import Point
import numpy as np
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .convert import pose_message

#: visualization_msgs/Marker type of each MarkerSpec kind.
MARKER_TYPES = {
    'line_list': Marker.LINE_LIST,
    'triangle_list': Marker.TRIANGLE_LIST,
    'sphere_list': Marker.SPHERE_LIST,
    'cylinder': Marker.CYLINDER,
    'cube': Marker.CUBE,
}


def _point_factory():
    """
    Return a fast ``make(x, y, z) -> Point`` for float coordinates.

    A marker of a meshed station holds tens of thousands of points; the
    generated constructor checks every field (about 1.1 us a point), while
    filling the slots of a new instance directly takes a sixth of that. The
    shortcut is used only if it gives a Point equal to the constructor's.
    """
    new = Point.__new__

    def make(x, y, z):
        p = new(Point)
        p._x, p._y, p._z, p._check_fields = x, y, z, False
        return p
    try:
        if make(1.0, -2.0, 3.5) == Point(x=1.0, y=-2.0, z=3.5):
            return make
    except (AttributeError, TypeError):
        pass
    return lambda x, y, z: Point(x=x, y=y, z=z)


_make_point = _point_factory()


def marker_message(spec, stamp):
    """
    Return the visualization_msgs/Marker of one MarkerSpec.

    Parameters
    ----------
    spec : discus_ros.scene.MarkerSpec
        Namespace, id, kind, frame, points, colour, pose and scale.
    stamp : builtin_interfaces.msg.Time
        Header stamp (zero: RViz uses the latest transform).

    Returns
    -------
    visualization_msgs.msg.Marker
        Action ADD, lifetime 0 (forever), not frame-locked.

    """
    msg = Marker()
    msg.header.stamp = stamp
    msg.header.frame_id = spec.frame_id
    msg.ns = spec.namespace
    msg.id = int(spec.marker_id)
    msg.type = MARKER_TYPES[spec.kind]
    msg.action = Marker.ADD
    msg.pose = pose_message(spec.position, spec.orientation)
    s = msg.scale
    s.x, s.y, s.z = (float(v) for v in spec.scale)
    r, g, b, a = (float(v) for v in spec.color)
    msg.color = ColorRGBA(r=r, g=g, b=b, a=a)
    pts = np.asarray(spec.points, dtype=np.float64).reshape(-1, 3).tolist()
    msg.points = [_make_point(x, y, z) for x, y, z in pts]
    msg.frame_locked = False
    return msg


def delete_all_marker(stamp=None, frame_id='', namespace=''):
    """
    Return a Marker with action DELETEALL (clears the markers of the display).

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time, optional
        Header stamp (default zero).
    frame_id : str
        Header frame (not needed by RViz for DELETEALL).
    namespace : str
        Namespace (empty: every namespace).

    Returns
    -------
    visualization_msgs.msg.Marker

    """
    msg = Marker()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.ns = namespace
    msg.action = Marker.DELETEALL
    return msg


def marker_array_message(specs, stamp, delete_all=False):
    """
    Return the MarkerArray of a MarkerSpec list.

    Parameters
    ----------
    specs : sequence of discus_ros.scene.MarkerSpec
        The markers (:func:`discus_ros.scene.marker_data`).
    stamp : builtin_interfaces.msg.Time
        Stamp of every marker.
    delete_all : bool
        Lead with a DELETEALL marker, so that markers of a previous model
        (other components, other ids) disappear.

    Returns
    -------
    visualization_msgs.msg.MarkerArray

    """
    msg = MarkerArray()
    markers = [delete_all_marker(stamp)] if delete_all else []
    markers.extend(marker_message(spec, stamp) for spec in specs)
    msg.markers = markers
    return msg
