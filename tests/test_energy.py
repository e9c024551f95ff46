"""Seed 1's central claim: with the swing mass on (10) the two-mass system is conservative in SS."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gait.energy import conserved_energy, midstance_leg_length, spring_energy
from gait.planar import cross
from gait.trajectory import ConstrainedSwing, seed1_events, solve_constraint
from gait.twomass import rigid_ss_acceleration, simulate_rigid_ss

M_P, M_A, G, L = 10.0, 1.0, 9.81, 0.5
EV = seed1_events(0.0, 0.09, 0.0122, 0.30, L)


def _phase_one(lean=-0.30, condition="condition_2", bz=0.0):
    p0 = L * np.array([np.sin(lean), np.cos(lean)])
    return p0, solve_constraint(p0, EV.pp_ii, np.array([-0.30, 0.0]), EV.pa_ii, condition, bz)


def _rigid_variation(C, B, p0, speed, t_end=0.15):
    dp0 = speed * np.array([p0[1], -p0[0]]) / L
    t, p, dp = simulate_rigid_ss(p0, dp0, C, B, M_P, M_A, G, dt=1e-4, t_end=t_end)
    n = len(t)
    e = conserved_energy(p, dp, np.broadcast_to(C, (n, 2, 2)), np.broadcast_to(B, (n, 2)), M_P, M_A, G)
    assert np.allclose(np.linalg.norm(p, axis=1), L, atol=1e-8)  # the rigid leg held
    return float(e.max() - e.min())


@settings(max_examples=20, deadline=None)
@given(st.floats(-0.40, -0.15), st.floats(0.4, 1.2))
def test_condition_2_energy_is_invariant_with_a_rigid_leg(lean, speed):
    """Assumption 3 exact: (12d) stays constant to < 1e-6 J along the true motion."""
    p0, (C, B) = _phase_one(lean)
    assert _rigid_variation(C, B, p0, speed) < 1e-6


def test_condition_2_invariant_in_phases_two_and_three():
    swing = ConstrainedSwing(EV)
    for phase, p0 in ((1, EV.pp_ii), (2, EV.pp_iii)):
        C, B = swing.C[phase], swing.B[phase]
        assert _rigid_variation(C, B, p0, 0.4, t_end=0.05) < 1e-6


def test_condition_1_is_approximate_and_a_large_bz_breaks_it():
    """(E2): the non-integrable remainder grows with b_z -- why our fifth equation keeps b_z small."""
    p0, (C, B) = _phase_one(condition="condition_1", bz=0.03)
    small = _rigid_variation(C, B, p0, 0.8)
    p0, (C2, B2) = _phase_one(condition="condition_1", bz=-1.9)
    large = _rigid_variation(C2, B2, p0, 0.8)
    assert 1e-6 < small < 0.03  # approximate, unlike Condition 2
    assert large > 10 * small


def test_total_angular_momentum_changes_by_gravity_only():
    """Assumption 2 (no moment at the foot): d/dt sum(m p x dp) = -sum(m p x g) in the model."""
    p0, (C, B) = _phase_one()
    dp = np.array([0.5, 0.3])
    ddp = rigid_ss_acceleration(p0, dp, C, B, M_P, M_A, G)
    p_a, ddp_a = C @ p0 + B, C @ ddp
    g = np.array([0.0, -G])  # gravity acceleration, pointing down
    dL = M_P * cross(p0, ddp) + M_A * cross(p_a, ddp_a)
    assert dL == pytest.approx(M_P * cross(p0, g) + M_A * cross(p_a, g), abs=1e-9)


def test_energy_of_a_standing_pendulum_is_its_potential():
    C, B = np.eye(2), np.zeros(2)
    e = conserved_energy(np.array([0.0, L]), np.zeros(2), C, B, M_P, M_A, G)
    assert e == pytest.approx((M_P + M_A) * G * L)


def test_spring_energy_and_midstance_compression():
    assert spring_energy(np.array([0.0, 0.49]), 0.5, 10000.0) == pytest.approx(0.5)
    assert spring_energy(np.array([0.0, 0.51]), 0.5, 10000.0) == 0.0
    l_mid = midstance_leg_length(0.5, 10000.0, M_P, M_A, G, 0.3)
    load = (M_P + M_A) * G - M_P * 0.3**2 / l_mid
    assert 10000.0 * (0.5 - l_mid) == pytest.approx(load, rel=1e-6)
