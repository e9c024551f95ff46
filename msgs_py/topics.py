"""Topic names and QoS profiles: the public contract of the node graph (DESIGN §4).

Control streams (joint states, model state, phase, energy, joint commands, ``/odom``, ``/clock``): each
publisher offers reliable delivery from a keep-last history of STREAM_DEPTH samples, so every reader
chooses. A wall-clock loop reads them best effort (:data:`SAMPLE_QOS`): a late sample is worth less than
the next one, a lost one is not waited for, and no publisher ever blocks on a slow subscriber (keep last).
A lockstep graph reads them reliably (:data:`LOCKSTEP_SAMPLE_QOS`, the nodes' ``lockstep`` parameter): a
sample lost on the way is sent again, so no period depends on the machine's load; and its observers (the
recorder, the trial monitor) read them reliably too and report how far they have read on
``/walker/observed``, which the sim's lockstep waits for (walker_ros.lockstep), so the sample they have
not read yet is still in every publisher's history. Plans and diagnostics are reliable; the latest plan
is transient-local so a node (re)started mid-walk gets it at once.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = [
    "CLOCK", "CMD_VEL", "COMMAND_QOS", "COMMAND_SOURCES", "CONTROLLERS", "CONTROL_QOS", "DIAGNOSTICS",
    "DIAGNOSTICS_QOS", "ENERGY", "ENERGY_PLANNER", "ESTOP", "JOINT_COMMANDS", "JOINT_STATES", "JOY",
    "JOY_QOS", "KICK_CONTROLLER", "LOCKSTEP_COMMAND_QOS", "LOCKSTEP_SAMPLE_QOS", "MARKERS",
    "MARKERS_QOS", "OBSERVED", "OBSERVED_QOS", "OBSERVER_LEAD_MAX", "OBSERVER_QOS", "ODOM", "PHASE",
    "PHASE_DETECTOR", "PLAN", "PLAN_QOS", "PUBLISHERS", "RECORDED", "ROBOT_DESCRIPTION", "SAMPLE_QOS",
    "STATE",
    "STATE_ESTIMATOR", "STEPS", "STEPS_QOS", "STEP_LENGTH", "STREAMS", "STREAM_DEPTH", "SWING_GENERATOR",
    "TAP", "TAP_QOS", "TELEOP", "TOPIC_QOS", "TRIAL_INFO", "TRIAL_INFO_QOS", "TRIAL_OBSERVED",
    "USER_QOS", "VIZ", "command_qos", "sample_qos",
]

JOINT_STATES = "/joint_states"
STATE = "/walker/state"
PHASE = "/walker/phase"
PLAN = "/walker/plan"
ENERGY = "/walker/energy"
STEPS = "/walker/steps"  # walker_interfaces/StepSummary, one per step (kick_controller)
MARKERS = "/walker/markers"  # visualization_msgs/MarkerArray in frame `world`, ~30 Hz of wall time (viz)
JOINT_COMMANDS = "/joint_commands"
CMD_VEL = "/cmd_vel"
STEP_LENGTH = "/walker/step_length"  # std_msgs/Float64: the stride (m) of the steps planned from now on
DIAGNOSTICS = "/diagnostics"
CLOCK = "/clock"
ODOM = "/odom"  # nav_msgs/Odometry: the sim's ground truth (the boom's encoders on the robot)
ESTOP = "/walker/estop"  # std_msgs/Bool: true disables every motor of the hardware bridge (latched there)
JOY = "/joy"  # sensor_msgs/Joy from a joystick driver (the ROS 2 joy package) -> teleop
TAP = "/walker/tap"  # a composed graph's control-rate topics, batched for observers (msgs_py.tap)
TRIAL_INFO = "/walker/trial_info"  # walker_interfaces/TrialInfo, transient local: survives a SIGKILL
#: std_msgs/String, transient local: the robot's URDF, made from the MuJoCo model (sim_bridge.urdf)
ROBOT_DESCRIPTION = "/robot_description"
#: std_msgs/Header from each observer of a lockstep graph: frame_id its node name, stamp the sample up to
#: which it holds every control stream (msgs_py.stamps.StreamProgress); the sim's lockstep waits for it
OBSERVED = "/walker/observed"

#: the controller nodes' names (also their executables' names)
STATE_ESTIMATOR = "state_estimator"
PHASE_DETECTOR = "phase_detector"
ENERGY_PLANNER = "energy_planner"
KICK_CONTROLLER = "kick_controller"
SWING_GENERATOR = "swing_generator"
VIZ = "viz"  # draws /walker/markers; not a controller
TELEOP = "teleop"  # /joy -> /cmd_vel, /walker/step_length, the planner's ~/stop and ~/start, the e-stop
#: the five controllers, in the order the graph starts them
CONTROLLERS = (STATE_ESTIMATOR, PHASE_DETECTOR, ENERGY_PLANNER, KICK_CONTROLLER, SWING_GENERATOR)
#: the nodes whose /joint_commands the bridges act on (header.frame_id): the sim's lockstep sources and
#: the hardware bridge's allowlist
COMMAND_SOURCES = (KICK_CONTROLLER, SWING_GENERATOR)
#: how many publishers a topic has once its graph is up, where more than one: a reader that must not miss
#: a topic's first messages (the recorder before its first acknowledgement) waits to be matched to all of
#: them (discovery may show the second late) and to have taken a message from each
PUBLISHERS = {JOINT_COMMANDS: len(COMMAND_SOURCES)}

#: what the sim's lockstep lets an observer fall behind at most (periods, the bridges'
#: ``observer_lead``), and what each control stream's publisher keeps for it -- with room for the
#: samples in flight
OBSERVER_LEAD_MAX = 100
STREAM_DEPTH = 128
#: every control stream's publisher: reliable for the readers that ask for it (a lockstep graph and its
#: observers), best effort for the others; keep last, so it never blocks
CONTROL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=STREAM_DEPTH,
                         reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
#: what the per-sample chain subscribes with on a wall-clock loop: best effort, 3 deep. A node that falls
#: behind works through at most 3 stale samples -- depth 8 measured 18 ms p50 at 1 kHz against 5.5 ms
#: with depth 1 at 500 Hz.
SAMPLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=3, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
#: ... and in lockstep: reliable (a lost sample is sent again, never answered by a lockstep timeout); the
#: lockstep has at most two samples in flight, and a paused sim republishes its sample, so 8 deep holds all
LOCKSTEP_SAMPLE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=8,
                                 reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
#: what the bridges subscribe /joint_commands with (best effort on a wall-clock loop, reliable in
#: lockstep): two publishers send one message each per sample, so depth 1 would drop one
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
LOCKSTEP_COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                                  reliability=ReliabilityPolicy.RELIABLE)
PLAN_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                             reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
USER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE)
#: what the teleop reads /joy with: best effort, so it matches any joystick driver (joy's is reliable, 10
#: deep); a lost message is repeated by the driver's autorepeat, and a silent joystick stops the walk
JOY_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE)
#: an observer of the control streams that must miss no sample (the trial monitor): reliable, with a
#: queue of 2 s at 1 kHz
OBSERVER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2000, reliability=ReliabilityPolicy.RELIABLE)
#: the observers' acknowledgements: reliable, a few deep (each supersedes the one before)
OBSERVED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
#: one message per step: reliable, volatile (``ros2 topic echo --once`` shows the next step, not the first
#: of a history), 100 deep for a slow reader
STEPS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
#: what a viewer takes: reliable (RViz's default; a best-effort reader matches it too), the newest only
MARKERS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: latched like the plan: a recorder that joins late (or a bag cut by a SIGKILL) still has the metadata
TRIAL_INFO_QOS = PLAN_QOS
#: reliable, so no batch is lost; 100 deep on a keep-last writer, so a slow recorder never blocks the loop
TAP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)

#: topic -> QoS, for recorders and tests
TOPIC_QOS = {
    JOINT_STATES: CONTROL_QOS, STATE: CONTROL_QOS, PHASE: CONTROL_QOS, ENERGY: CONTROL_QOS,
    JOINT_COMMANDS: CONTROL_QOS, PLAN: PLAN_QOS, DIAGNOSTICS: DIAGNOSTICS_QOS, CMD_VEL: USER_QOS,
    STEP_LENGTH: USER_QOS, CLOCK: CONTROL_QOS, ODOM: CONTROL_QOS, TRIAL_INFO: TRIAL_INFO_QOS,
    ESTOP: USER_QOS, TAP: TAP_QOS, OBSERVED: OBSERVED_QOS, ROBOT_DESCRIPTION: PLAN_QOS, STEPS: STEPS_QOS,
    MARKERS: MARKERS_QOS, JOY: JOY_QOS,
}

#: what the recorder writes by default (a trial's bag)
RECORDED = (JOINT_STATES, JOINT_COMMANDS, STATE, PHASE, PLAN, ENERGY, STEPS, TRIAL_INFO, CMD_VEL,
            STEP_LENGTH, DIAGNOSTICS, CLOCK, ODOM)
#: what a graph trial's recorder must listen to before the sim runs
TRIAL_OBSERVED = (JOINT_STATES, JOINT_COMMANDS, STATE, PHASE, ENERGY, ODOM, CLOCK, TRIAL_INFO)
#: the control streams: one message per sample (two on /joint_commands, one per source), each stamped
#: with its sample's time -- what an observer's acknowledgement covers (msgs_py.stamps)
STREAMS = (JOINT_STATES, JOINT_COMMANDS, STATE, PHASE, ENERGY, ODOM, CLOCK)


def sample_qos(lockstep: bool) -> QoSProfile:
    """What a node of the per-sample chain subscribes the control streams with."""
    return LOCKSTEP_SAMPLE_QOS if lockstep else SAMPLE_QOS


def command_qos(lockstep: bool) -> QoSProfile:
    """What a bridge subscribes ``/joint_commands`` with."""
    return LOCKSTEP_COMMAND_QOS if lockstep else COMMAND_QOS
