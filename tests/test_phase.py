"""Phase logic: DS -> SS_I -> SS_II -> SS_III -> DS with events i-iv."""

import numpy as np
import pytest

from gait.phase import Event, Phase, advance

THETA_III = 0.26


def _adv(phase, theta, ds_time=0.0, swing_down=False):
    new, ev = advance(np.array([phase]), np.array([theta]), np.array([THETA_III]), np.array([ds_time]),
                      np.array([swing_down]))
    return Phase(new[0]), Event(ev[0])


def test_a_full_step():
    assert _adv(Phase.DS, -0.30) == (Phase.DS, Event.NONE)
    assert _adv(Phase.DS, -0.25) == (Phase.SS_I, Event.LIFT_OFF)  # lean passed -theta_iii
    assert _adv(Phase.DS, -0.30, ds_time=0.6) == (Phase.SS_I, Event.LIFT_OFF)  # timeout
    assert _adv(Phase.SS_I, -0.01) == (Phase.SS_I, Event.NONE)
    assert _adv(Phase.SS_I, 0.0) == (Phase.SS_II, Event.MIDSTANCE)
    assert _adv(Phase.SS_II, 0.27) == (Phase.SS_III, Event.MOTION_FIX)
    assert _adv(Phase.SS_III, 0.29, swing_down=True) == (Phase.DS, Event.TOUCHDOWN)


def test_touchdown_only_after_midstance():
    assert _adv(Phase.SS_I, -0.2, swing_down=True) == (Phase.SS_I, Event.NONE)
    assert _adv(Phase.SS_II, 0.1, swing_down=True) == (Phase.DS, Event.TOUCHDOWN)


def test_one_transition_per_sample_batch():
    phase = np.array([Phase.DS, Phase.SS_I, Phase.SS_II, Phase.SS_III])
    theta = np.full(4, 0.5)  # past every threshold
    new, ev = advance(phase, theta, np.full(4, THETA_III), np.zeros(4), np.zeros(4, bool))
    assert new.tolist() == [Phase.SS_I, Phase.SS_II, Phase.SS_III, Phase.SS_III]
    assert ev.tolist() == [Event.LIFT_OFF, Event.MIDSTANCE, Event.MOTION_FIX, Event.NONE]


def test_tracker_walks_a_step_and_counts_it():
    from gait.phase import PhaseTracker

    tr = PhaseTracker(theta_iii=THETA_III)
    seq = [(0.00, -0.30, True), (0.02, -0.25, True), (0.30, 0.01, False), (0.55, 0.27, False),
           (0.60, 0.29, True)]
    got = [tr.update(t, th, down) for t, th, down in seq]
    assert [e for _, e in got] == [Event.NONE, Event.LIFT_OFF, Event.MIDSTANCE, Event.MOTION_FIX,
                                   Event.TOUCHDOWN]
    assert tr.phase == Phase.DS and tr.step_index == 1
    assert tr.time_in_phase(0.65) == pytest.approx(0.05)
    assert tr.update(1.2, -0.30, True) == (Phase.SS_I, Event.LIFT_OFF)  # DS timeout (0.5 s)
