"""Topic names and QoS profiles: the public contract of the node graph (DESIGN §4).

Control streams (joint states, model state, phase, energy, joint commands) are best effort with depth 1:
a late sample is worth less than the next one, and no publisher may block on a slow subscriber. Plans
and diagnostics are reliable; the latest plan is transient-local so a node (re)started mid-walk gets it
at once.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

__all__ = [
    "CLOCK", "CMD_VEL", "COMMAND_QOS", "COMMAND_SOURCES", "CONTROLLERS", "CONTROL_QOS", "DIAGNOSTICS",
    "DIAGNOSTICS_QOS", "ENERGY", "ENERGY_PLANNER", "ESTOP", "JOINT_COMMANDS", "JOINT_STATES",
    "KICK_CONTROLLER", "OBSERVER_QOS", "ODOM", "PHASE", "PHASE_DETECTOR", "PLAN", "PLAN_QOS", "RECORDED",
    "SAMPLE_QOS", "STATE", "STATE_ESTIMATOR", "STEP_LENGTH", "SWING_GENERATOR", "TAP", "TAP_QOS",
    "TOPIC_QOS", "TRIAL_INFO", "TRIAL_INFO_QOS", "TRIAL_OBSERVED", "USER_QOS",
]

JOINT_STATES = "/joint_states"
STATE = "/walker/state"
PHASE = "/walker/phase"
PLAN = "/walker/plan"
ENERGY = "/walker/energy"
JOINT_COMMANDS = "/joint_commands"
CMD_VEL = "/cmd_vel"
STEP_LENGTH = "/walker/step_length"  # std_msgs/Float64: the stride (m) of the steps planned from now on
DIAGNOSTICS = "/diagnostics"
CLOCK = "/clock"
ODOM = "/odom"  # nav_msgs/Odometry: the sim's ground truth (the boom's encoders on the robot)
ESTOP = "/walker/estop"  # std_msgs/Bool: true disables every motor of the hardware bridge (latched there)
TAP = "/walker/tap"  # a composed graph's control-rate topics, batched for observers (msgs_py.tap)
TRIAL_INFO = "/walker/trial_info"  # std_msgs/String JSON, transient local: survives a SIGKILL

#: the controller nodes' names (also their executables' names)
STATE_ESTIMATOR = "state_estimator"
PHASE_DETECTOR = "phase_detector"
ENERGY_PLANNER = "energy_planner"
KICK_CONTROLLER = "kick_controller"
SWING_GENERATOR = "swing_generator"
#: the five controllers, in the order the graph starts them
CONTROLLERS = (STATE_ESTIMATOR, PHASE_DETECTOR, ENERGY_PLANNER, KICK_CONTROLLER, SWING_GENERATOR)
#: the nodes whose /joint_commands the bridges act on (header.frame_id): the sim's lockstep sources and
#: the hardware bridge's allowlist
COMMAND_SOURCES = (KICK_CONTROLLER, SWING_GENERATOR)

CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
#: what the per-sample chain subscribes with: best effort like the streams (so it matches their publishers)
#: but 3 deep. The sim's lockstep has at most two samples in flight, so it never loses one (a lost sample
#: would make the run depend on timing); on a real-time loop a node that falls behind works through at
#: most 3 stale samples -- depth 8 measured 18 ms p50 at 1 kHz against 5.5 ms with depth 1 at 500 Hz.
SAMPLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=3, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
#: what the bridges subscribe /joint_commands with: two publishers send one message each per sample, so
#: depth 1 would drop one
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
PLAN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
USER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: an observer of the control-rate streams that must miss no sample (the trial monitor): best effort like
#: the streams, with a queue of 2 s at 1 kHz
OBSERVER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2000,
                          reliability=ReliabilityPolicy.BEST_EFFORT)
#: latched like the plan: a recorder that joins late (or a bag cut by a SIGKILL) still has the metadata
TRIAL_INFO_QOS = PLAN_QOS
#: reliable, so no batch is lost; 100 deep on a keep-last writer, so a slow recorder never blocks the loop
TAP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

#: topic -> QoS, for recorders and tests
TOPIC_QOS = {
    JOINT_STATES: CONTROL_QOS, STATE: CONTROL_QOS, PHASE: CONTROL_QOS, ENERGY: CONTROL_QOS,
    JOINT_COMMANDS: CONTROL_QOS, PLAN: PLAN_QOS, DIAGNOSTICS: DIAGNOSTICS_QOS, CMD_VEL: USER_QOS,
    STEP_LENGTH: USER_QOS, CLOCK: qos_profile_sensor_data, ODOM: CONTROL_QOS, TRIAL_INFO: TRIAL_INFO_QOS,
    ESTOP: USER_QOS, TAP: TAP_QOS,
}

#: what the recorder writes by default (a trial's bag)
RECORDED = (JOINT_STATES, JOINT_COMMANDS, STATE, PHASE, PLAN, ENERGY, TRIAL_INFO, CMD_VEL, STEP_LENGTH,
            DIAGNOSTICS, CLOCK, ODOM)
#: what a graph trial's recorder must listen to before the sim runs
TRIAL_OBSERVED = (JOINT_STATES, JOINT_COMMANDS, STATE, PHASE, ENERGY, ODOM, CLOCK, TRIAL_INFO)
