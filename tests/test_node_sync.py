"""The controller nodes act on each state with ITS phase and its step's plan, whatever the arrival order."""

from msgs_py.records import WalkerPhase, WalkerState
from nodes._convert import PlanGate, StampPairs


def st(ms):
    return WalkerState(stamp_sec=0, stamp_nanosec=ms * 1_000_000)


def ph(ms, step=0):
    return WalkerPhase(stamp_sec=0, stamp_nanosec=ms * 1_000_000, step_index=step)


def test_pairs_meet_in_either_order_and_stay_bounded():
    got = []
    pairs = StampPairs(lambda s, p: got.append((s.stamp_nanosec, p.stamp_nanosec)), keep=4)
    pairs.add_a(st(1))
    pairs.add_b(ph(1))
    pairs.add_b(ph(2))
    pairs.add_a(st(2))
    assert got == [(1_000_000, 1_000_000), (2_000_000, 2_000_000)]
    for ms in range(10, 30):  # states whose phases never come
        pairs.add_a(st(ms))
    assert len(pairs._a) == 4


def test_samples_of_a_step_wait_for_its_plan():
    acted = []
    gate = PlanGate(lambda s, p: acted.append((p.stamp_nanosec // 1_000_000, gate.plan_step)),
                    max_wait_s=0.02)
    gate.plan(0)
    gate.sample(st(1), ph(1, step=0))
    gate.sample(st(2), ph(2, step=1))  # touchdown: step 1 begins, its plan is not in yet
    gate.sample(st(3), ph(3, step=1))
    assert acted == [(1, 0)]
    gate.plan(1)
    assert acted == [(1, 0), (2, 1), (3, 1)]  # in order, with the new plan


def test_a_late_plan_releases_the_samples():
    acted = []
    gate = PlanGate(lambda s, p: acted.append(p.stamp_nanosec // 1_000_000), max_wait_s=0.02)
    gate.plan(0)
    for ms in range(10, 40):
        gate.sample(st(ms), ph(ms, step=1))
    assert acted and acted[0] == 10 and gate.late == len(acted)
    assert acted == list(range(10, 10 + len(acted)))  # still in order
