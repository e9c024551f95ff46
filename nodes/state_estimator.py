"""``state_estimator``: ``/joint_states`` -> ``/walker/state``, one model state per sensor sample.

Which leg stands (spring contact with hysteresis), the pendulum and swing masses over its foot, and each
foot's ground reaction force from its spring and hip effort (seed 2 App. A.5); the math is
gait.estimator.StateEstimator (and gait.contact). Each state carries the stamp of the joint sample it
came from.

    ros2 run intermittent_walker state_estimator --ros-args --params-file params/robot.yaml
"""

from __future__ import annotations

from sensor_msgs.msg import JointState

from gait.estimator import StateEstimator
from gait.params import EstimatorParams, RobotParams
from msgs_py.joints import joint_state_from_cdr
from msgs_py.records import WalkerState, stamp_ns
from msgs_py.topics import CONTROL_QOS, JOINT_STATES, STATE, STATE_ESTIMATOR
from walker_ros.node import NodeConfig, StreamParams, WalkerNode
from walker_ros.realtime import RealtimeParams
from walker_ros.runtime import run_node


class StateEstimatorNode(WalkerNode):
    def __init__(self, **kwargs):
        super().__init__(STATE_ESTIMATOR, (RobotParams, EstimatorParams, RealtimeParams, StreamParams),
                         **kwargs)
        self._estimator = self._make(self.config)
        self.on_config(lambda cfg: setattr(self, "_estimator", self._make(cfg)))
        self.published = 0
        self._pub = self.create_record_publisher(WalkerState, STATE, CONTROL_QOS)
        self.create_tapped_subscription(JointState, JOINT_STATES, self._on_joint_states, self.sample_qos)
        self.clock_from_samples()

    @staticmethod
    def _make(config: NodeConfig) -> StateEstimator:
        robot, est = config[RobotParams], config[EstimatorParams]
        return StateEstimator.from_params(robot, est)

    def _on_joint_states(self, data: bytes) -> None:
        """A raw ``/joint_states`` message (msgs_py.joints.joint_state_from_cdr reads it, with
        decode_joint_state's checks)."""
        try:
            sample = joint_state_from_cdr(data, JOINT_STATES)
            self.sample_time(stamp_ns(sample.stamp_sec, sample.stamp_nanosec))
            s = self._estimator.update(sample.position, sample.velocity, sample.effort)
        except (ValueError, ArithmeticError) as err:  # CodecError, a joint missing, an impossible pose
            self.reject(JOINT_STATES, err)
            return
        vectors = (s.p_p, s.dp_p, s.p_a, s.dp_a, s.stance_grf, s.rear_grf)
        (x_p, z_p), (dx_p, dz_p), (x_a, z_a), (dx_a, dz_a), (fx_s, fz_s), (fx_r, fz_r) = (
            map(float, v) for v in vectors)
        state = WalkerState(
            stamp_sec=sample.stamp_sec, stamp_nanosec=sample.stamp_nanosec, stance_left=s.stance_left,
            x_p_m=x_p, z_p_m=z_p, dx_p_mps=dx_p, dz_p_mps=dz_p, x_a_m=x_a, z_a_m=z_a, dx_a_mps=dx_a,
            dz_a_mps=dz_a, stance_foot_x_m=s.stance_foot_x, rear_foot_x_m=s.rear_foot_x,
            stance_spring_m=s.stance_spring, rear_spring_m=s.rear_spring, contact_left=s.contact_left,
            contact_right=s.contact_right, grf_stance_x_n=fx_s, grf_stance_z_n=fz_s, grf_rear_x_n=fx_r,
            grf_rear_z_n=fz_r, hip_z_m=s.hip_z)
        self._pub.publish(state)
        self.published += 1

    def diagnostic_values(self) -> dict[str, str]:
        return {"states published": str(self.published)}


def main(args: list[str] | None = None) -> int:
    return run_node(StateEstimatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
