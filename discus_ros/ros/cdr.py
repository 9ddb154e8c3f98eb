"""
The node's messages in their serialized form (CDR): read a wrench, refill an output in place.

A ROS 2 message travels serialized as CDR (XCDR1, what Fast DDS writes): a 4-byte
encapsulation header (``00 01``: little-endian plain CDR; ``00 00``: big-endian), then
the fields in order, each primitive aligned to its own size counted from the end of
that header; a string is a uint32 length (the NUL included), its bytes and a NUL; a
sequence is a uint32 count, then its elements. So in a message that starts with a
``std_msgs/Header`` the stamp is ``int32 sec, uint32 nanosec`` at bytes 4-11, and in
one whose last field is a run of float64 (WrenchStamped's six components, PoseArray's
poses, Float64MultiArray's ``data``) those values are its last 8 n bytes.

:class:`SerializedMessage` serializes a message once with rclpy and then rewrites only
those bytes: the integration thread publishes an output (``Publisher.publish`` takes
the bytes, rclpy's ``publish_raw``) without building, filling and serializing a
message object, a third of the cost for the per-child loads and a quarter for the
poses (docs/performance.md, 1 kHz output). A subscriber reads them as the same
message filled with the same values; only the alignment padding may differ from
what rclpy would serialize (it holds whatever the serializer's buffer held; test_ros_convert).
:func:`wrench_from_cdr` reads a taken WrenchStamped the same way; the message-object
conversions it falls back on are :mod:`discus_ros.ros.convert`.
"""

import struct

from geometry_msgs.msg import WrenchStamped
import numpy as np

#: CDR encapsulation of a little-endian plain CDR stream (what Fast DDS writes here).
_CDR_LE = b'\x00\x01'
#: ... and of a big-endian one.
_CDR_BE = b'\x00\x00'


def wrench_from_cdr(data):
    """
    Return ``(frame, (Fx, Fy, Fz, Mx, My, Mz), (sec, nanosec))`` of a serialized WrenchStamped.

    ``data``: a raw take (4-byte CDR encapsulation, then the fields), read without a
    message object (a seventh of a deserialized take). Little-endian CDR is read here
    (stamp, frame_id with its length and NUL, six float64 aligned to 8 after the
    encapsulation); any other goes through rclpy. ValueError: not a WrenchStamped.
    """
    data = bytes(data)
    if data[:2] != _CDR_LE:
        from rclpy.serialization import deserialize_message
        from discus_ros.ros.convert import wrench_from_message
        msg = deserialize_message(data, WrenchStamped)
        frame, values = wrench_from_message(msg)
        return frame, tuple(values.tolist()), (msg.header.stamp.sec, msg.header.stamp.nanosec)
    try:
        sec, nanosec, length = struct.unpack_from('<iII', data, 4)
        end = 16 + length
        if end > len(data) or (length and data[end - 1] != 0):
            raise ValueError('bad frame_id length')
        frame = data[16:end - 1].decode('utf-8') if length else ''
        values = struct.unpack_from('<6d', data, end + (-(end - 4)) % 8)
    except (struct.error, UnicodeDecodeError) as exc:
        raise ValueError(f'not a WrenchStamped: {exc}') from None
    return frame, values, (sec, nanosec)


class SerializedMessage:
    """
    A message serialized once, whose stamp and trailing float64 values are rewritten in place.

    Parameters
    ----------
    msg : ROS message
        The template: every field but the stamp and the trailing values as published
        (frame_id, layout, sizes).
    doubles : int
        How many float64 end the message (WrenchStamped 6, PoseArray 7 per pose,
        Float64MultiArray ``len(data)``).
    stamped : bool
        Whether the message starts with a ``std_msgs/Header`` (its stamp is rewritten
        by :meth:`stamp`).

    Raises
    ------
    ValueError
        A serialized form that is not plain CDR, or shorter than its header and values.

    """

    def __init__(self, msg, doubles, stamped=True):
        from rclpy.serialization import serialize_message
        raw = serialize_message(msg)
        kind = raw[:2]
        if kind not in (_CDR_LE, _CDR_BE):
            raise ValueError(f'not plain CDR: encapsulation {raw[:4].hex()}')
        order = '<' if kind == _CDR_LE else '>'
        self.doubles_count = int(doubles)
        self._offset = len(raw) - 8 * self.doubles_count
        if self._offset < (12 if stamped else 4):
            raise ValueError(f'{len(raw)} bytes cannot end with {self.doubles_count} float64')
        self._buf = bytearray(raw)
        self._stamped = stamped
        self._stamp = struct.Struct(order + 'iI').pack_into
        self._dtype = np.dtype(order + 'f8')

    def stamp(self, sec, nanosec):
        """Rewrite the header stamp: ``sec`` (int32) and ``nanosec`` (uint32)."""
        if self._stamped:
            self._stamp(self._buf, 4, sec, nanosec)

    def put(self, values, start=0):
        """Rewrite the trailing float64 values from index ``start`` with ``values`` (flattened)."""
        block = np.asarray(values, dtype=self._dtype).tobytes()
        first = self._offset + 8 * start
        if first + len(block) > len(self._buf):
            raise ValueError(f'{len(block) // 8} values from {start} overrun '
                             f'{self.doubles_count}')
        self._buf[first:first + len(block)] = block

    def data(self):
        """Return the serialized message as it stands (bytes, for ``Publisher.publish``)."""
        return bytes(self._buf)
