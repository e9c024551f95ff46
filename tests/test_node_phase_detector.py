"""phase_detector in-process: the phase per state, and the contact events of seed 2 A.5 (slip, early
lift-off, fall) on /walker/phase and counted on /diagnostics."""

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.parameter import Parameter

from gait.contact import ContactKind
from gait.phase import Phase
from msgs_py.records import WalkerPhase, WalkerState
from msgs_py.topics import CONTROL_QOS, DIAGNOSTICS, DIAGNOSTICS_QOS, PHASE, STATE
from msgs_py.typed import from_msg, message_class, to_msg
from nodes.phase_detector import PhaseDetector


@pytest.fixture
def graph(ros):
    node = ros.add(PhaseDetector(context=ros.context))
    phases, diags = [], []
    ros.node.create_subscription(message_class(WalkerPhase), PHASE,
                                 lambda m: phases.append(from_msg(WalkerPhase, m, PHASE)), CONTROL_QOS)
    ros.node.create_subscription(DiagnosticArray, DIAGNOSTICS, diags.append, DIAGNOSTICS_QOS)
    pub = ros.node.create_publisher(message_class(WalkerState), STATE, CONTROL_QOS)
    assert ros.spin_until(lambda: pub.get_subscription_count() and node.count_subscribers(PHASE))
    return node, pub, phases, diags, ros.spin_until


def state(ms, fx_left, fz_left=100.0, **kw):
    """Standing in double support, the left foot ahead (the stance foot), 1 ms apart."""
    return WalkerState(stamp_sec=1, stamp_nanosec=ms * 1_000_000, stance_left=True, x_p_m=-0.15, z_p_m=0.45,
                       contact_left=True, contact_right=True, grf_stance_x_n=fx_left, grf_stance_z_n=fz_left,
                       grf_rear_x_n=5.0, grf_rear_z_n=60.0, **{"hip_z_m": 0.46, **kw})


def test_a_slip_goes_out_on_the_phase_and_is_counted(graph):
    node, pub, phases, diags, spin_until = graph
    assert node.set_parameters([Parameter("friction_mu", value=0.5)])[0].successful
    assert not node.set_parameters([Parameter("friction_mu", value=0.0)])[0].successful
    for ms in range(8):  # |fx| = 0.8 fz, outside the cone of 0.5 for 8 samples: raised at the 5th
        pub.publish(to_msg(state(ms, fx_left=-80.0)))
        assert spin_until(lambda n=ms: len(phases) == n + 1)
    assert [p.phase for p in phases] == [int(Phase.DS)] * 8
    flagged = [(p.stamp_nanosec // 1_000_000, p.contact_event, p.contact_event_left) for p in phases
               if p.contact_event]
    assert flagged == [(4, int(ContactKind.SLIP), True)]
    assert spin_until(lambda: any(s.values for d in diags for s in d.status
                                  if s.name.endswith("phase_detector") and s.level == DiagnosticStatus.WARN),
                      timeout=5.0)
    status = next(s for d in reversed(diags) for s in d.status if s.name.endswith("phase_detector"))
    values = {kv.key: kv.value for kv in status.values}
    assert values["contact slip left"] == "1" and values["contact slip right"] == "0"
    assert values["contact last"] == "slip left at 1.004 s"
    assert "1 contact event(s), last: slip left" in status.message


def test_a_fall_is_reported_once(graph):
    node, pub, phases, _, spin_until = graph
    for ms in range(3):
        pub.publish(to_msg(state(ms, fx_left=-20.0, hip_z_m=0.3)))
        assert spin_until(lambda n=ms: len(phases) == n + 1)
    assert [p.contact_event for p in phases] == [int(ContactKind.FALL), 0, 0]
    assert node.contact.counts[(ContactKind.FALL, "left")] == 1
