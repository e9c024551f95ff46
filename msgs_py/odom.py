"""``/clock`` and ``/odom``: a simulated plant's time and ground truth, serialized (DESIGN §4).

The sim bridge publishes them for the MuJoCo biped, and so does the hardware bridge for its emulated robot
(``emulate: true``); the plant is anything with sim_bridge.sim.WalkerSim's ``torso_pose`` and
``torso_orientation``. Both go out every control period, so they are written as CDR bytes directly
(:func:`ground_truth`), as msgs_py.joints writes ``/joint_states``: building the rclpy messages
(Odometry is six nested messages and two 36-float covariances) cost the bridge more than the physics
step. :func:`odom_from_cdr` reads back what a trial's monitor needs of an ``/odom`` message.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from .records import CodecError
from .topics import ODOM

__all__ = ["OdomSample", "Plant", "clock_cdr", "ground_truth", "odom_from_cdr"]

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little endian; alignment counts from after it
_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")
_POSE = struct.Struct("<7d")  # position x, y, z; orientation x, y, z, w
_TWIST = struct.Struct("<6d")  # linear x, y, z; angular x, y, z
_NO_COVARIANCE = bytes(36 * 8)  # float64[36] of zeros: "unknown", as an Odometry() has it


class Plant(Protocol):
    """What :func:`ground_truth` reads of a plant (sim_bridge.sim.WalkerSim)."""

    def torso_pose(self) -> tuple[Sequence[float], Sequence[float]]: ...

    def torso_orientation(self) -> Sequence[float]: ...


@dataclass(frozen=True)
class OdomSample:
    """What a trial's monitor reads of an ``/odom`` message: its stamp, the torso's position and its linear
    velocity in the world frame."""

    stamp_ns: int
    position: tuple[float, float, float]
    velocity: tuple[float, float, float]


def clock_cdr(stamp_ns: int) -> bytes:
    """rosgraph_msgs/Clock at ``stamp_ns``, serialized."""
    return _ENCAPSULATION + _STAMP.pack(*divmod(stamp_ns, 1_000_000_000))


def _string(out: bytearray, text: str) -> None:
    raw = text.encode() + b"\0"
    out += bytes(-(len(out) - 4) % 4) + _U32.pack(len(raw)) + raw


def ground_truth(plant: Plant, stamp_ns: int, frame: str = "odom",
                 child: str = "torso") -> tuple[bytes, bytes]:
    """``/clock`` at ``stamp_ns`` and ``/odom`` -- the torso's pose, and its linear velocity in the world
    frame (ground truth), not the child frame -- as serialized rosgraph_msgs/Clock and nav_msgs/Odometry
    (covariances zero, angular velocity zero)."""
    pos, vel = plant.torso_pose()
    w, x, y, z = plant.torso_orientation()
    out = bytearray(_ENCAPSULATION)
    out += _STAMP.pack(*divmod(stamp_ns, 1_000_000_000))
    _string(out, frame)
    _string(out, child)
    out += bytes(-(len(out) - 4) % 8)
    out += _POSE.pack(*pos, x, y, z, w) + _NO_COVARIANCE + _TWIST.pack(*vel, 0.0, 0.0, 0.0) + _NO_COVARIANCE
    return clock_cdr(stamp_ns), bytes(out)


def odom_from_cdr(data: bytes, topic: str = ODOM) -> OdomSample:
    """The :class:`OdomSample` of a serialized little-endian nav_msgs/Odometry; CodecError naming
    ``topic`` for bytes that are not one."""
    try:
        if data[:2] != _ENCAPSULATION[:2]:
            raise ValueError("not little-endian CDR")
        sec, nanosec = _STAMP.unpack_from(data, 4)
        off = 12
        for _ in range(2):  # header.frame_id, child_frame_id
            off += -(off - 4) % 4
            (n,) = _U32.unpack_from(data, off)
            off += 4 + n
        off += -(off - 4) % 8
        px, py, pz, *_ = _POSE.unpack_from(data, off)
        vx, vy, vz, *_ = _TWIST.unpack_from(data, off + _POSE.size + len(_NO_COVARIANCE))
    except (ValueError, struct.error) as err:
        raise CodecError(topic, None, f"not an Odometry: {err}") from err
    return OdomSample(sec * 1_000_000_000 + nanosec, (px, py, pz), (vx, vy, vz))
