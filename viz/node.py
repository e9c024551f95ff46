"""``viz``: ``/walker/markers``, the robot drawn for RViz and Foxglove (viz.scene), at ``rate_hz`` of wall
time, outside the control-rate path (a frame is drawn from the newest joint states, state and speed).

The control-rate streams (``/joint_states``, ``/walker/state``, ``/odom``) are subscribed best effort, one
deep, on a node no executor spins: nothing runs per message, and each frame takes the newest of each
(the recorder's batched intake, trials.recorder). ``/walker/plan`` and ``/walker/steps`` come through
ordinary subscriptions (once per step). The torso's speed is ``/odom``'s where a bridge publishes it (the
sim; the emulated robot), else the estimated state's ``dx_p_mps``.

    ros2 run intermittent_walker viz --ros-args --params-file params/robot.yaml
    ros2 topic echo --once /walker/markers
"""

from __future__ import annotations

from dataclasses import dataclass

import rclpy
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

from gait.params import RobotParams
from msgs_py.joints import joint_state_from_cdr
from msgs_py.records import CodecError, StepSummary, WalkerPlan, WalkerState
from msgs_py.topics import (
    JOINT_STATES,
    MARKERS,
    MARKERS_QOS,
    ODOM,
    PLAN,
    PLAN_QOS,
    STATE,
    STEPS,
    STEPS_QOS,
    VIZ,
)
from msgs_py.typed import from_cdr, message_class
from walker_config import spec as param
from walker_ros.node import WalkerNode
from walker_ros.runtime import run_node

from .markers import marker_array
from .scene import scene

__all__ = ["Viz", "VizParams", "main"]

#: the newest message only, and none waited for
_LATEST = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class VizParams:
    rate_hz: float = param(30.0, "Hz", "frames of /walker/markers per second of wall time", lo=0.5, hi=120.0)
    frame_id: str = param("world", "", "the frame the markers are drawn in")


def _odom_speed(data: bytes) -> float:
    """The torso's forward speed in a serialized nav_msgs/Odometry; CodecError for bytes that are not one."""
    import math

    from rclpy.serialization import deserialize_message

    try:
        v = float(deserialize_message(data, Odometry).twist.twist.linear.x)
    except Exception as err:  # rclpy raises a bare RuntimeError for bytes it cannot read
        raise CodecError(ODOM, None, f"not an Odometry: {err}") from err
    if not math.isfinite(v):
        raise CodecError(ODOM, "twist.twist.linear.x", f"value is {v}: not a finite number")
    return v


class Viz(WalkerNode):
    def __init__(self, **kwargs):
        super().__init__(VIZ, (RobotParams, VizParams), **kwargs)
        p = self.config[VizParams]
        self.frames = 0
        self.latest: dict[str, object] = {}  # what the next frame draws from
        self.plan: WalkerPlan | None = None
        self.last_step: StepSummary | None = None
        self._pub = self.create_publisher(MarkerArray, MARKERS, MARKERS_QOS)
        self.subscribe_record(WalkerPlan, PLAN, PLAN_QOS, lambda r: setattr(self, "plan", r))
        self.subscribe_record(StepSummary, STEPS, STEPS_QOS, lambda r: setattr(self, "last_step", r))
        self._intake = rclpy.create_node(f"{VIZ}_intake", context=self.context)
        kinds = {JOINT_STATES: JointState, STATE: message_class(WalkerState), ODOM: Odometry}
        self._streams = {t: self._intake.create_subscription(kind, t, lambda _: None, _LATEST, raw=True)
                         for t, kind in kinds.items()}
        self.create_timer(1.0 / p.rate_hz, self.frame, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _take(self) -> None:
        """The newest message of each control-rate stream, if one came since the last frame."""
        for topic, sub in self._streams.items():
            newest = None
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, True)) is not None:
                    newest = taken[0]
            if newest is None:
                continue
            try:
                if topic == JOINT_STATES:
                    self.latest[topic] = joint_state_from_cdr(newest, topic).position
                elif topic == STATE:
                    self.latest[topic] = from_cdr(WalkerState, newest, topic)
                else:
                    self.latest[topic] = _odom_speed(newest)
            except CodecError as err:
                self.reject(topic, err)

    def frame(self) -> None:
        """Draw and publish one frame (nothing before the first joint states)."""
        self._take()
        positions = self.latest.get(JOINT_STATES)
        if positions is None:
            return
        state = self.latest.get(STATE)
        speed = self.latest.get(ODOM, None if state is None else state.dx_p_mps)
        try:
            shapes = scene(self.config[RobotParams], positions, state=state, plan=self.plan, speed_mps=speed,
                           last_step=self.last_step)
        except KeyError as err:
            self.reject(JOINT_STATES, CodecError(JOINT_STATES, err.args[0], "missing: cannot draw the robot"))
            return
        stamp = self.get_clock().now().to_msg()
        self._pub.publish(marker_array(shapes, self.config[VizParams].frame_id, stamp))
        self.frames += 1

    def diagnostic_values(self) -> dict[str, str]:
        return {"frames": str(self.frames), "have plan": str(self.plan is not None)}

    def destroy_node(self) -> None:
        self._intake.destroy_node()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(Viz, args)


if __name__ == "__main__":
    raise SystemExit(main())
