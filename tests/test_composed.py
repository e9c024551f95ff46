"""The five nodes composed in one process on one in-process bus (walker_ros.intra), as ``walker graph
--composed`` runs them: the commands are those of the same nodes exchanging the walker topics over DDS,
sample for sample, and every walker topic still reaches other subscribers over DDS."""

from conftest import RosProbe
from sensor_msgs.msg import JointState
from test_graph import step_samples

from msgs_py.joints import decode_joint_command, encode_joint_state
from msgs_py.records import EnergyStatus, WalkerPhase, WalkerPlan, WalkerState
from msgs_py.topics import (
    CONTROL_QOS,
    ENERGY,
    JOINT_COMMANDS,
    JOINT_STATES,
    PHASE,
    PLAN,
    PLAN_QOS,
    SAMPLE_QOS,
    STATE,
)
from msgs_py.typed import from_msg, message_class
from nodes.energy_planner import EnergyPlanner
from nodes.kick_controller import KickController
from nodes.phase_detector import PhaseDetector
from nodes.state_estimator import StateEstimatorNode
from nodes.swing_generator import SwingGenerator
from walker_ros.intra import IntraProcess

RECORDS = {STATE: WalkerState, PHASE: WalkerPhase, PLAN: WalkerPlan, ENERGY: EnergyStatus}


def run_step(intra_process: bool) -> tuple[dict, dict]:
    """Play one walking step into the composed nodes; return the commands by (stamp, source) and the
    records seen over DDS by topic."""
    ros = RosProbe()
    try:
        bus = IntraProcess() if intra_process else None
        ros.add(*(cls(context=ros.context, intra_process=bus) for cls in (
            StateEstimatorNode, PhaseDetector, EnergyPlanner, KickController, SwingGenerator)))
        commands, seen = {}, {topic: [] for topic in RECORDS}

        def on_command(msg):
            c = decode_joint_command(msg)
            commands[(c.stamp_ns, c.source)] = c

        # 3 deep, as a bridge takes them: the two controllers answer each sample back to back
        ros.node.create_subscription(JointState, JOINT_COMMANDS, on_command, SAMPLE_QOS)
        for topic, cls in RECORDS.items():
            ros.node.create_subscription(message_class(cls), topic,
                                         lambda m, t=topic, c=cls: seen[t].append(from_msg(c, m, t)),
                                         PLAN_QOS if topic == PLAN else CONTROL_QOS)
        pub = ros.node.create_publisher(JointState, JOINT_STATES, CONTROL_QOS)
        assert ros.spin_until(lambda: pub.get_subscription_count() and ros.node.count_publishers(STATE))
        for k, s in enumerate(step_samples()):
            pub.publish(encode_joint_state(s))
            stamp = s.stamp_sec * 10**9 + s.stamp_nanosec
            # one sample at a time: both controllers have answered (the first sample only starts the
            # kick's clock: no kick command for it), and the observers have the records
            sources = ("swing_generator",) if k == 0 else ("swing_generator", "kick_controller")
            assert ros.spin_until(lambda st=stamp, src=sources: all((st, n) in commands for n in src)
                                  and seen[STATE] and seen[STATE][-1].stamp_ns == st
                                  and seen[PHASE] and seen[PHASE][-1].stamp_ns == st)
        assert ros.spin_until(lambda: len(seen[PLAN]) >= 2)
        return commands, seen
    finally:
        ros.close()


def test_the_bus_changes_nothing_the_nodes_do():
    bus_commands, bus_seen = run_step(intra_process=True)
    dds_commands, dds_seen = run_step(intra_process=False)
    samples = step_samples()
    assert len(bus_commands) >= 2 * len(samples) - 1  # both controllers answer every sample
    assert bus_commands == dds_commands  # the same commands, float for float
    for topic in (STATE, PHASE, ENERGY):  # every record of every sample still goes out on DDS
        assert [r.stamp_ns for r in bus_seen[topic]] == [r.stamp_ns for r in dds_seen[topic]], topic
    assert bus_seen[STATE] == dds_seen[STATE] and bus_seen[PHASE] == dds_seen[PHASE]
    assert [p.step_index for p in bus_seen[PLAN]][:2] == [0, 1]


def test_a_composed_sim_bridge_steps_in_the_chain_and_drives_the_nodes_clocks(ros):
    """``walker graph --composed --with-sim-bridge``: the bridge first on the bus, the five nodes after it.
    Every lockstep period is answered inside the bridge's own publish (no period waits, none times out),
    the nodes' clocks follow the sim time with no /clock subscription of their own, and a DDS subscriber
    in another context still gets the samples and both controllers' commands."""
    from rclpy.parameter import Parameter

    from sim_bridge.bridge_node import SimBridge

    sim_time = [Parameter("use_sim_time", value=True), Parameter("lockstep", value=True)]
    bus = IntraProcess()
    bridge = ros.add(SimBridge(context=ros.context, intra_process=bus, parameter_overrides=sim_time))
    nodes = [ros.add(cls(context=ros.context, intra_process=bus, parameter_overrides=sim_time)) for cls in (
        StateEstimatorNode, PhaseDetector, EnergyPlanner, KickController, SwingGenerator)]
    for node in (bridge, *nodes):  # each takes its sim time from the samples (WalkerNode.clock_from_samples)
        assert not any(s.topic_name == "/clock" for s in node.subscriptions), node.get_name()
    outside = RosProbe()  # another process's view: its own context, over DDS
    try:
        heard = {"js": 0, "kick_controller": 0, "swing_generator": 0}

        def on_command(msg):
            heard[msg.header.frame_id] = heard.get(msg.header.frame_id, 0) + 1

        outside.node.create_subscription(JointState, JOINT_STATES,
                                         lambda m: heard.__setitem__("js", heard["js"] + 1), CONTROL_QOS)
        outside.node.create_subscription(JointState, JOINT_COMMANDS, on_command, CONTROL_QOS)
        assert ros.spin_until(lambda: bridge.steps >= 200, bridge=bridge)
        assert bridge.gate.timeouts == 0 and not bridge.fell
        t_ns = round(bridge.sim.time_s * 1e9)
        for node in nodes:
            assert node.get_clock().now().nanoseconds == t_ns, node.get_name()
        assert outside.spin_until(lambda: min(heard.values()) > 0, timeout=20.0), heard
    finally:
        outside.close()
