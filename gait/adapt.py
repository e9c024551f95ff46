"""Step-to-step adaptation of the kick's target energy (beyond seed 1; docs/errata.md E17).

Seed 1's kick (15) closes the loop on the energy (12) + (A5) *during* double support, but what single
support then conserves is not what the kick saw: on the robot the landing leg's spring is still settling
(compressed past its load, its damper taking energy for ~0.1 s after the touchdown) and the rear leg's
push is mostly over within 20 ms, so the kick acts on a transient and stops short. Measured in MuJoCo the
energy in single support ends 0.05-0.12 J below the target (14), more at speed, and the robot walks
0.02-0.06 m/s slow; that shortfall depends on the gain, the speed and the robot, so no fixed offset fits.

The midstance (event ii) measures it once per step: the hip's speed there against the plan's target.
:class:`EnergyAdapter` turns that error into the energy the model says separates the two midstance states
(gait.planner.StepPlanner.midstance_energy_gap: (12) with E15's pendulum speed) and adds ``gain`` of it
to an offset that the next plans add to their target (14). The plant passes an offset through about one
to one (measured: +0.05 J raises the midstance energy by 0.045-0.050 J at 0.1-0.5 m/s), so a gain of
0.65 takes about two thirds of the error out every step (0.8 oscillated at 0.1 m/s, 1.0 fell once at
0.15). Single support keeps its zero input for this: only the next double support's target moves.

Learned only from a walking step whose stance leg keeps its length: on the flat, and on stairs from the
steps onto the next tread up or along a tread (their single support conserves (12) + (A5) as on the flat;
climbing, that is every other step, so the offset is learned on the way up as well -- errata E21). A
start, a stop's last step and the stairs' transitions have their own energy terms. Not from the first
``settle_steps`` midstances after the gait starts walking or the target changes (the start push's speed
and the kick catching up with a new target are transients, not bias: learned from, they overcorrect), and
only from an error within ``window_mps``: a larger one is a disturbance (a push), which the next kick
answers by itself. Within the window an error counts at most ``clip_mps``, so a push inside it moves the
offset no more than a small bias would (unclipped, a +10 N push late in a step set the next steps 0.036
m/s slow), and a large bias is learned over a few steps. The offset is clamped to ``limit_j``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .estimator import ModelState
from .kinematics import stance_leg_length
from .planner import GaitMode, StepPlan, StepPlanner

__all__ = ["EnergyAdapter", "hip_speed"]


def hip_speed(planner: StepPlanner, s: ModelState) -> float:
    """The hip's forward speed (the boom's): the pendulum mass lies on the stance leg ``lam(l)`` from the
    foot, so near midstance the hip moves ``l / lam(l)`` times as fast (E15)."""
    radius = math.hypot(float(s.p_p[0]), float(s.p_p[1]))
    return float(s.dp_p[0]) * float(stance_leg_length(planner.robot, radius)) / radius


@dataclass
class EnergyAdapter:
    """The learned offset of the kick's target (J), from each walking midstance."""

    gain: float = 0.0  # per step, of the energy gap; 0: off (GaitParams.adapt_gain; params/gait.yaml 0.65)
    window_mps: float = 0.15  # midstance errors larger than this are disturbances, not bias
    limit_j: float = 0.5
    clip_mps: float = 0.02  # an error counts at most this much
    settle_steps: int = 3  # midstances not learned from after a start or a change of the target
    offset_j: float = 0.0
    learned: int = 0  # midstances it learned from
    skipped: int = 0  # walking midstances outside the window
    last_error_mps: float = math.nan  # hip speed minus target at the last walking midstance
    _target: float = math.nan  # the target of the midstances counted in _since
    _since: int = 0  # walking midstances at that target since the gait started walking

    @classmethod
    def from_gait(cls, gait) -> EnergyAdapter:
        return cls(gait.adapt_gain, gait.adapt_window_mps, gait.adapt_limit_j, gait.adapt_clip_mps,
                   gait.adapt_settle_steps)

    def configure(self, gait) -> None:
        """Live parameters; the offset learned so far is kept."""
        self.gain, self.window_mps, self.limit_j = gait.adapt_gain, gait.adapt_window_mps, gait.adapt_limit_j
        self.settle_steps, self.clip_mps = gait.adapt_settle_steps, gait.adapt_clip_mps
        self.offset_j = min(max(self.offset_j, -self.limit_j), self.limit_j)

    def midstance(self, planner: StepPlanner, plan: StepPlan, s: ModelState) -> bool:
        """Event ii of a step planned by ``plan``, state ``s``: learn from it (True) or not (False)."""
        if plan.mode != GaitMode.WALK:  # a start or a stop: what follows settles again
            self._since = 0
            return False
        if plan.target_speed_mps != self._target:
            self._target, self._since = plan.target_speed_mps, 0
        self._since += 1
        if self.gain <= 0.0 or plan.stairs:
            return False
        speed = hip_speed(planner, s)
        error = speed - plan.target_speed_mps
        if not math.isfinite(error):
            return False
        self.last_error_mps = error
        if self._since <= self.settle_steps:
            return False
        if abs(error) > self.window_mps:
            self.skipped += 1
            return False
        # a large error moves the offset only as far as one of clip_mps would: a push inside the window is
        # not taken for a bias of its size, and a real bias that large is learned over a few steps
        clipped = min(max(error, -self.clip_mps), self.clip_mps)
        gap = planner.midstance_energy_gap(plan, plan.target_speed_mps + clipped)
        self.offset_j = min(max(self.offset_j + self.gain * gap, -self.limit_j), self.limit_j)
        self.learned += 1
        return True
