"""The bridges' lockstep gate (walker_ros.lockstep.CommandGate), ROS-free, on an injected clock: the
command sources it waits for each period, and the observers it never runs further than ``lead`` periods
ahead of."""

import math

import pytest

from walker_ros.lockstep import CommandGate

MS = 1_000_000  # ns
SOURCES = ("kick_controller", "swing_generator")


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def stepped_to(gate: CommandGate, k: int) -> None:
    """Sample ``k`` (stamp k ms) is out, and every source answered sample k - 1."""
    gate.stepped()
    gate.published(k * MS)
    for s in gate.sources:
        gate.receive(s, (k - 1) * MS)


def make(observers=("recorder",), lead=16):
    clock = Clock()
    return CommandGate(SOURCES, MS, observers=observers, lead=lead, now=clock), clock


def test_the_plant_runs_while_the_observer_is_within_its_lead_and_waits_beyond_it():
    gate, clock = make()
    gate.observed("recorder", 0)
    for k in range(1, 17):
        stepped_to(gate, k)
        assert gate.due(0.5, 10.0) == 0.0, k  # acknowledged sample 0, 16 periods of lead
    stepped_to(gate, 17)
    assert gate.due(0.5, 10.0) == pytest.approx(10.0) and gate.behind == ("recorder",)
    gate.observed("recorder", 1 * MS)
    assert gate.due(0.5, 10.0) == 0.0 and gate.behind == ()
    assert gate.observer_timeouts == 0 and gate.timeouts == 0


def test_an_observer_that_never_acknowledges_holds_the_plant_until_its_timeout_then_is_left_behind():
    gate, clock = make()
    stepped_to(gate, 1)
    assert gate.due(0.5, 10.0) == pytest.approx(10.0)  # not heard from yet: waited for
    clock.t = 10.0
    assert gate.due(0.5, 10.0) == 0.0
    assert gate.observers_timed_out == ("recorder",) and gate.observer_timeouts == 1
    for k in range(2, 100):  # no longer waited for, and no longer counted
        stepped_to(gate, k)
        assert gate.due(0.5, 10.0) == 0.0 and not gate.observers_timed_out
    assert gate.observer_timeouts == 1 and gate.values()["observers not waited for"] == "recorder"
    gate.observed("recorder", 50 * MS)  # acknowledges, but still more than 16 periods behind 99
    assert "recorder" in gate.unwatched
    gate.observed("recorder", 90 * MS)  # caught up: waited for again
    assert not gate.unwatched
    for k in range(100, 107):
        stepped_to(gate, k)
        assert gate.due(0.5, 10.0) == 0.0
    stepped_to(gate, 107)
    assert gate.due(0.5, 10.0) > 0 and gate.behind == ("recorder",)


def test_a_command_timeout_is_counted_once_while_an_observer_still_holds_the_sample():
    gate, clock = make()
    gate.stepped()
    gate.published(MS)
    gate.receive("kick_controller", 0)  # swing_generator never answers
    clock.t += 0.5
    assert gate.due(0.5, 10.0) > 0  # the recorder has acknowledged nothing: it holds sample 1
    assert gate.timeouts == 1 and gate.timed_out and gate.missing == ("swing_generator",)
    for _ in range(5):  # polled again while the recorder holds it: the same timeout
        gate.due(0.5, 10.0)
    assert gate.timeouts == 1


def test_a_silent_source_is_not_waited_for_until_it_sends_again():
    """A controller whose heartbeat stopped (the bridge's liveness sets ``silent``) costs no more timeouts
    (the hardware bridge's 2 s of damping would otherwise take 2000 of them); once it sends a command again
    it is waited for again."""
    gate, clock = make()
    gate.observed("recorder", 10**12)
    for k in range(1, 6):
        gate.stepped()
        gate.published(k * MS)
        gate.receive("kick_controller", (k - 1) * MS)  # swing_generator dead from the start
        if k == 1:  # not yet known to be silent: waited for
            assert gate.due(0.5, 10.0) == pytest.approx(0.5)
            clock.t += 0.5
            assert gate.due(0.5, 10.0) == 0.0 and gate.timed_out
            gate.silent = {"swing_generator"}  # its heartbeat stopped (walker_ros.liveness)
            continue
        assert gate.due(0.5, 10.0) == 0.0 and not gate.timed_out, k
        assert gate.missing == ("swing_generator",)
    assert gate.timeouts == 1 and gate.values()["sources not waited for"] == "swing_generator"
    gate.receive("swing_generator", 4 * MS)  # restarted: waited for again
    gate.stepped()
    gate.published(6 * MS)
    gate.receive("kick_controller", 5 * MS)
    assert gate.due(0.5, 10.0) == pytest.approx(0.5) and gate.missing == ("swing_generator",)
    assert gate.values()["sources not waited for"] == ""


def test_a_gate_without_observers_waits_for_the_sources_only():
    gate, clock = make(observers=())
    for k in range(1, 200):
        stepped_to(gate, k)
        assert gate.due(0.5, math.inf) == 0.0
    assert "observers" not in gate.values()
    gate.observed("recorder", 0)  # not one of its observers: ignored
    assert gate.acked == {}


def test_the_slowest_of_several_observers_sets_the_pace():
    gate, clock = make(observers=("recorder", "walker_trial_monitor"), lead=16)
    gate.observed("recorder", 100 * MS)
    gate.observed("walker_trial_monitor", 0)
    stepped_to(gate, 17)
    assert gate.due(0.5, 10.0) > 0 and gate.behind == ("walker_trial_monitor",)
    assert gate.values()["waiting now for observers"] == "walker_trial_monitor"


def test_the_sources_heard_from_are_on_diagnostics():
    """``commands heard from``: every source that has sent a command, in the gate's order -- what
    ``walker trial --realtime`` waits for before it lets the plant run (a realtime plant does not wait for
    commands, and the controllers' publishers may not have found the bridge yet when the monitor hears
    their streams)."""
    gate, _ = make(observers=())
    assert gate.values()["commands heard from"] == ""
    gate.receive("swing_generator", 0)
    assert gate.values()["commands heard from"] == "swing_generator"
    gate.receive("kick_controller", 0)
    assert gate.values()["commands heard from"] == "kick_controller, swing_generator"
