"""``/joint_states`` and ``/joint_commands``: sensor_msgs/JointState by joint name (DESIGN §2, §4).

Joint names are the public contract. Commands carry, in ``header.stamp``, the stamp of the sensor sample
they answer, so the bridge measures sensor->command latency every tick. :func:`decode_joint_state` and
:func:`decode_joint_command` reject malformed input with :class:`~msgs_py.records.CodecError` naming the
topic and the joint: unknown joint names, length mismatches, NaN/inf -- except that in a command a NaN
marks a joint that column does not command (one message can carry hip efforts beside leg positions, as
ros2_control reads a NaN command).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from builtin_interfaces.msg import Time
from sensor_msgs.msg import JointState

from .records import CodecError, stamp_ns

__all__ = [
    "ACTUATED_JOINTS", "BOOM_JOINTS", "JOINT_NAMES", "SPRING_JOINTS", "JointCommand", "JointSample",
    "decode_joint_command", "decode_joint_state", "encode_joint_command", "encode_joint_state",
]

ACTUATED_JOINTS = ("left_hip", "left_leg", "right_hip", "right_leg")
SPRING_JOINTS = ("left_spring", "right_spring")
BOOM_JOINTS = ("boom_x", "boom_z", "boom_pitch")
JOINT_NAMES = ACTUATED_JOINTS + SPRING_JOINTS + BOOM_JOINTS


@dataclass(frozen=True)
class JointSample:
    """One ``/joint_states`` sample: name -> position (m or rad) and velocity; effort where measured."""

    stamp_sec: int
    stamp_nanosec: int
    position: dict[str, float]
    velocity: dict[str, float]
    effort: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class JointCommand:
    """One ``/joint_commands`` message: per actuated joint a position, velocity and/or effort target
    (a missing entry means "not commanded"), stamped with the sample it answers. ``source`` (in
    ``header.frame_id``) names the node that sent it: the sim bridge's lockstep waits for each source."""

    stamp_sec: int
    stamp_nanosec: int
    position: dict[str, float] = field(default_factory=dict)
    velocity: dict[str, float] = field(default_factory=dict)
    effort: dict[str, float] = field(default_factory=dict)
    source: str = ""

    @property
    def stamp_ns(self) -> int:
        return stamp_ns(self.stamp_sec, self.stamp_nanosec)


def _stamp(sec: int, nanosec: int) -> Time:
    return Time(sec=int(sec), nanosec=int(nanosec))


def encode_joint_state(sample: JointSample) -> JointState:
    msg = JointState()
    msg.header.stamp = _stamp(sample.stamp_sec, sample.stamp_nanosec)
    names = list(sample.position)
    msg.name = names
    msg.position = [float(sample.position[n]) for n in names]
    msg.velocity = [float(sample.velocity.get(n, 0.0)) for n in names]
    msg.effort = [float(sample.effort[n]) for n in names] if sample.effort else []
    return msg


def _columns(msg: JointState, topic: str, allowed: tuple[str, ...], nan_is_absent: bool = False
             ) -> dict[str, dict[str, float]]:
    names = list(msg.name)
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise CodecError(topic, dup, "joint named twice")
    for n in names:
        if n not in allowed:
            raise CodecError(topic, n, f"unknown joint (expected one of {', '.join(allowed)})")
    out = {}
    for col in ("position", "velocity", "effort"):
        values = list(getattr(msg, col))
        if values and len(values) != len(names):
            raise CodecError(topic, col, f"{len(values)} values for {len(names)} joints")
        for n, v in zip(names, values, strict=False):
            if not math.isfinite(v) and not (nan_is_absent and math.isnan(v)):
                raise CodecError(topic, n, f"{col} is {v}: not a finite number")
        out[col] = {n: float(v) for n, v in zip(names, values, strict=False) if not math.isnan(v)}
    return out


def decode_joint_state(msg: JointState, topic: str = "/joint_states") -> JointSample:
    cols = _columns(msg, topic, JOINT_NAMES)
    if not cols["position"] and msg.name:
        raise CodecError(topic, "position", "joint states without positions")
    return JointSample(msg.header.stamp.sec, msg.header.stamp.nanosec, cols["position"], cols["velocity"],
                       cols["effort"])


def encode_joint_command(cmd: JointCommand) -> JointState:
    names = list(dict.fromkeys([*cmd.position, *cmd.velocity, *cmd.effort]))
    msg = JointState()
    msg.header.stamp = _stamp(cmd.stamp_sec, cmd.stamp_nanosec)
    msg.header.frame_id = cmd.source
    msg.name = names
    # JointState has no per-entry "absent" marker: a column is given for every named joint or left empty,
    # and NaN marks a joint the column does not command (as ros2_control reads a NaN command).
    for col in ("position", "velocity", "effort"):
        values = getattr(cmd, col)
        if values:
            bad = [n for n, v in values.items() if not math.isfinite(v)]
            if bad:
                raise ValueError(f"joint command: {col} of {', '.join(bad)} is not a finite number")
            setattr(msg, col, [float(values.get(n, math.nan)) for n in names])
    return msg


def decode_joint_command(msg: JointState, topic: str = "/joint_commands") -> JointCommand:
    cols = _columns(msg, topic, ACTUATED_JOINTS, nan_is_absent=True)
    return JointCommand(msg.header.stamp.sec, msg.header.stamp.nanosec, cols["position"], cols["velocity"],
                        cols["effort"], msg.header.frame_id)
