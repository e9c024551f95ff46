"""``/clock`` and ``/odom``: a simulated plant's time and ground truth as ROS messages (DESIGN §4).

The sim bridge publishes them for the MuJoCo biped, and so does the hardware bridge for its emulated robot
(``emulate: true``); the plant is anything with sim_bridge.sim.WalkerSim's ``torso_pose`` and
``torso_orientation``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

__all__ = ["Plant", "ground_truth"]


class Plant(Protocol):
    """What :func:`ground_truth` reads of a plant (sim_bridge.sim.WalkerSim)."""

    def torso_pose(self) -> tuple[Sequence[float], Sequence[float]]: ...

    def torso_orientation(self) -> Sequence[float]: ...


def ground_truth(plant: Plant, stamp_ns: int, frame: str = "odom", child: str = "torso"
                 ) -> tuple[Clock, Odometry]:
    """``/clock`` at ``stamp_ns`` and ``/odom``: the torso's pose, and its linear velocity in the world
    frame (ground truth), not the child frame."""
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = divmod(stamp_ns, 1_000_000_000)
    pos, vel = plant.torso_pose()
    odom = Odometry()
    odom.header.stamp = clock.clock
    odom.header.frame_id, odom.child_frame_id = frame, child
    pp, q = odom.pose.pose.position, odom.pose.pose.orientation
    pp.x, pp.y, pp.z = (float(v) for v in pos)
    q.w, q.x, q.y, q.z = (float(v) for v in plant.torso_orientation())
    lin = odom.twist.twist.linear
    lin.x, lin.y, lin.z = (float(v) for v in vel)
    return clock, odom
