"""The kick law (15): PID on E_err with output limit, displacement bounds and anti-windup."""

import numpy as np

from gait.kick import KickGains, KickLaw

DT = 1e-3


def test_proportional_rate_and_zero_input_when_inactive():
    law = KickLaw(KickGains(kp=0.5, rate_max_mps=10.0, lf_max_m=1.0), n=2)
    rate = law.step(np.array([1.0, 1.0]), DT, np.array([True, False]))
    assert np.allclose(rate, [0.5, 0.0])
    assert np.allclose(law.lf, [0.5 * DT, 0.0])


def test_rate_limit_and_displacement_bounds():
    law = KickLaw(KickGains(kp=100.0, rate_max_mps=1.0, lf_max_m=0.002, lf_min_m=-0.001), n=1)
    active = np.array([True])
    assert np.allclose(law.step(np.array([5.0]), DT, active), 1.0)
    for _ in range(10):
        law.step(np.array([5.0]), DT, active)
    assert law.lf[0] == 0.002
    assert law.step(np.array([5.0]), DT, active)[0] == 0.0  # at the bound: no further motion
    for _ in range(10):
        law.step(np.array([-5.0]), DT, active)
    assert law.lf[0] == -0.001


def test_anti_windup_freezes_integral_while_saturated():
    law = KickLaw(KickGains(kp=0.0, ki=10.0, rate_max_mps=0.01, lf_max_m=1.0), n=1)
    active = np.array([True])
    law.step(np.array([1.0]), DT, active)  # 0.01 -> not yet saturated
    frozen = law.integral.copy()
    for _ in range(100):
        law.step(np.array([1.0]), DT, active)
    assert law.integral[0] <= frozen[0] + 1.0 * DT  # did not wind up over 100 saturated samples
    rate = law.step(np.array([-1.0]), DT, active)
    assert rate[0] < 0.01  # leaves saturation at once when the error reverses (no wound-up integral)


def test_derivative_term_and_reset():
    law = KickLaw(KickGains(kp=0.0, kd=0.1, rate_max_mps=100.0, lf_max_m=1.0, lf_min_m=-1.0), n=1)
    active = np.array([True])
    assert law.step(np.array([1.0]), DT, active)[0] == 0.0  # no derivative on the first sample
    assert np.isclose(law.step(np.array([1.5]), DT, active)[0], 0.1 * 0.5 / DT)
    law.reset()
    assert law.lf[0] == 0.0 and law.integral[0] == 0.0
    assert law.step(np.array([3.0]), DT, active)[0] == 0.0
