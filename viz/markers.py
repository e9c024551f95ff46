"""viz.scene's shapes as a ``visualization_msgs/MarkerArray``."""

from __future__ import annotations

import math
from collections.abc import Sequence

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from .scene import Shape

__all__ = ["LIFETIME_S", "marker_array"]

_KIND = {"cube": Marker.CUBE, "sphere_list": Marker.SPHERE_LIST, "line_list": Marker.LINE_LIST,
         "line_strip": Marker.LINE_STRIP, "text": Marker.TEXT_VIEW_FACING}
#: a marker not refreshed for this long disappears (its publisher stopped)
LIFETIME_S = 1.0


def marker_array(shapes: Sequence[Shape], frame_id: str, stamp: Time) -> MarkerArray:
    """One marker per shape (namespace ``shape.ns``, id 0), in ``frame_id`` at ``stamp``."""
    out = MarkerArray()
    for shape in shapes:
        m = Marker(ns=shape.ns, id=0, type=_KIND[shape.kind], action=Marker.ADD, text=shape.text,
                   lifetime=Duration(sec=int(LIFETIME_S), nanosec=int(LIFETIME_S % 1 * 1e9)))
        m.header.frame_id, m.header.stamp = frame_id, stamp
        m.scale.x, m.scale.y, m.scale.z = shape.scale
        m.color = ColorRGBA(r=shape.colour[0], g=shape.colour[1], b=shape.colour[2], a=shape.colour[3])
        if shape.kind in ("cube", "text"):
            m.pose.position.x, m.pose.position.y, m.pose.position.z = shape.points[0]
        else:
            m.points = [Point(x=x, y=y, z=z) for x, y, z in shape.points]
        # pitch nose up: a rotation about -y
        m.pose.orientation.y, m.pose.orientation.w = -math.sin(shape.pitch / 2), math.cos(shape.pitch / 2)
        out.markers.append(m)
    return out
