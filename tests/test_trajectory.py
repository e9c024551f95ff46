"""The constrained trajectory (10) through the events (13a-13c), and the comparison curves."""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from gait.planar import det2, lean_angle, rotation
from gait.trajectory import ConstrainedSwing, CurveSwing, seed1_events, solve_constraint

events_args = st.tuples(
    st.floats(-0.1, 0.1),  # la_ii
    st.floats(0.02, 0.3),  # ha_ii
    st.floats(0.005, 0.05),  # ha_iii
    st.floats(0.15, 0.45),  # la_iv
    st.floats(0.4, 0.55),  # l_s
)
lift_lean = st.floats(-0.45, -0.1)


def _phases(ev, p_lift, a_lift):
    """The three swing phases' (p_start, p_end, a_start, a_end)."""
    return [(p_lift, ev.pp_ii, a_lift, ev.pa_ii), (ev.pp_ii, ev.pp_iii, ev.pa_ii, ev.pa_iii),
            (ev.pp_iii, ev.pp_iv, ev.pa_iii, ev.pa_iv)]


COLLINEAR = 1e-12  # gait.trajectory.solve_constraint refuses |det(p_s, p_e)| below this


@settings(max_examples=150, deadline=None)
@given(events_args, lift_lean, st.sampled_from(["condition_1", "condition_2"]), st.floats(-0.3, 0.3))
@example((0.0, 0.25, 0.05, 0.2, 0.4), -0.25, "condition_1", 0.0)  # event iii right above the foot
@example((0.0, 0.25, 0.05, 0.2, 0.4 + 1e-10), -0.25, "condition_2", 0.0)  # nearly so (det 1e-11): solved
def test_constraint_hits_every_event(args, lean, condition, bz):
    """(10) through every phase's events; refused (ValueError) exactly when a phase's pendulum events are
    collinear with the foot: event iii straight above it, as event ii always is, when
    ``l_a^iv**2 = 2 l_s h_a^iii`` (then ``alpha + beta = 90 deg``)."""
    la_ii, ha_ii, ha_iii, la_iv, l_s = args
    ev = seed1_events(la_ii, ha_ii, ha_iii, la_iv, np.array([l_s]))
    p_lift = l_s * np.array([[np.sin(lean), np.cos(lean)]])
    a_lift = np.array([[-la_iv, 0.0]])
    phases = _phases(ev, p_lift, a_lift)
    if min(abs(float(det2(np.stack([p_s, p_e], axis=-1))[0])) for p_s, p_e, _, _ in phases) < COLLINEAR:
        with pytest.raises(ValueError, match="collinear"):
            swing = ConstrainedSwing(ev, condition, bz)
            swing.lift_off(np.array([0]), p_lift, a_lift)
        return
    swing = ConstrainedSwing(ev, condition, bz)
    swing.lift_off(np.array([0]), p_lift, a_lift)
    for phase, (p_s, p_e, a_s, a_e) in enumerate(phases):
        ph = np.array([phase])
        for p, a in ((p_s, a_s), (p_e, a_e)):
            got, J, h = swing.evaluate(p, np.zeros_like(p), ph)
            assert np.allclose(got, a, atol=1e-9)
        C, B = swing.coefficients(ph)
        if condition == "condition_2":
            assert np.all(B == 0)
        else:
            assert B[0, 0] == 0 and B[0, 1] == pytest.approx(bz)


@settings(max_examples=100, deadline=None)
@given(events_args)
def test_corrected_beta_gives_the_clearance_and_keeps_leg_length(args):
    """(13c) with beta = asin(h_iii / l_iv): event iii is event iv rotated, the foot at height h_iii."""
    la_ii, ha_ii, ha_iii, la_iv, l_s = args
    ev = seed1_events(la_ii, ha_ii, ha_iii, la_iv, l_s)
    assert ev.pa_iii[..., 1] == pytest.approx(ha_iii)
    assert np.linalg.norm(ev.pp_iii) == pytest.approx(l_s)
    assert np.linalg.norm(ev.pp_iv - ev.pa_iv) == pytest.approx(l_s)  # touchdown leg = l_s (13b)
    assert float(lean_angle(ev.pp_iv) - lean_angle(ev.pp_iii)) == pytest.approx(np.arcsin(ha_iii / la_iv))


def test_printed_beta_has_no_angle():
    """The print's asin(l_iv / h_iii) is asin(24.6) for Table IV: the erratum is real."""
    assert 0.30 / 0.0122 > 1


def test_degenerate_events_are_refused():
    p = np.array([0.0, 0.5])
    with pytest.raises(ValueError, match="collinear"):
        solve_constraint(p, 2 * p, p, p)
    with pytest.raises(ValueError, match="unknown constraint condition"):
        solve_constraint(np.array([0.1, 0.5]), p, p, p, "condition_9")
    with pytest.raises(ValueError, match="stride"):
        seed1_events(0, 0.1, 0.01, 1.2, 0.5)


@pytest.mark.parametrize("method", ["cubic_spline", "bezier"])
def test_comparison_curves_pass_through_the_events(method):
    ev = seed1_events(0.0, 0.09, 0.0122, 0.30, np.array([0.49]))
    curve = CurveSwing(ev, method, 0.5)
    p_lift = np.array([[-0.15, 0.466]])
    a_lift = np.array([[-0.30, 0.0]])
    curve.lift_off(np.array([0]), p_lift, a_lift)
    for p, a in ((p_lift, a_lift), (ev.pp_ii, ev.pa_ii), (ev.pp_iii, ev.pa_iii), (ev.pp_iv, ev.pa_iv)):
        assert np.allclose(curve.position(p), a, atol=1e-9)


def test_curve_derivatives_match_finite_differences_of_a_motion():
    ev = seed1_events(0.0, 0.09, 0.0122, 0.30, np.array([0.49]))
    curve = CurveSwing(ev, "bezier", 0.5)
    curve.lift_off(np.array([0]), np.array([[-0.15, 0.466]]), np.array([[-0.30, 0.0]]))
    path = lambda t: np.array([[0.3 * t - 0.1, 0.48 + 0.01 * t**2]])  # noqa: E731
    t, dt = 0.2, 1e-4
    p, dp = path(t), (path(t + dt) - path(t - dt)) / (2 * dt)
    ddp = (path(t + dt) - 2 * path(t) + path(t - dt)) / dt**2
    _, J, h = curve.evaluate(p, dp, np.array([0]))
    a = lambda s: curve.position(path(s))  # noqa: E731
    dda = (a(t + dt) - 2 * a(t) + a(t - dt)) / dt**2
    assert np.allclose(J[0] @ ddp[0] + h[0], dda[0], atol=1e-3)


def test_rotation_is_ccw():
    assert np.allclose(rotation(np.pi / 2) @ [1.0, 0.0], [0.0, 1.0])
