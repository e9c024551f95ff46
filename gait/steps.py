"""Per-step summary of a walking trial, from a stream of samples: what ``walker trial`` / ``walker sweep``
print and what the acceptance checks read.

A step runs from one touchdown (event iv) to the next. For each step:

* ``midstance_speed``: the torso's horizontal speed at midstance (event ii, the pendulum over the stance
  foot; seed 1 §4.2 averages the hip speed over ``|theta| < 0.005`` rad, which at 1 kHz is the sample at
  the crossing);
* ``step_length``: how far the stance foot moved from the previous step's; ``period``: time between the
  touchdowns;
* ``energy``: the controlled energy (12) at the start of each phase (DS, SS_I, SS_II, SS_III);
* ``kick_work_j``: the energy the kick added over the double support, ``E(lift-off) - E(touchdown)``;
* ``terrain_height``: the ground height under the stance foot (stairs: the terrain hint).

Fed by the batch runner (trials.batch) and by the trial monitor (trials.monitor) alike, so both
report the same numbers for the same run.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from .phase import Event, Phase
from .planner import GaitMode

__all__ = ["REST_SPEED_MPS", "STEADY_SKIP", "Step", "StepLog", "StopWatch", "mean_sd", "steady_speeds"]

STEADY_SKIP = 3  # steps after the start (or a target change) that are not steady
REST_SPEED_MPS = 0.02  # torso speed below which a stopped robot is at rest (issue 7's acceptance)


@dataclass
class Step:
    index: int
    t: float  # touchdown that started the step, s
    stance_foot_x: float
    midstance_speed: float = math.nan
    step_length: float = math.nan
    period: float = math.nan
    energy: dict[str, float] = field(default_factory=dict)  # phase name -> E at its start, J
    kick_work_j: float = math.nan
    target_speed: float = math.nan
    terrain_height: float = 0.0  # ground height under the stance foot (the terrain hint, gait.terrain), m

    def as_dict(self) -> dict:
        d = asdict(self)
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


class StepLog:
    """Feed :meth:`sample` with every sample (or every sample that arrives: phase changes are detected
    from the phase value, so a dropped sample shifts a figure by one period, never loses a step).

    ``keep``: only the last ``keep`` steps stay in :attr:`steps` (a node that runs for hours); indices
    still count every step."""

    def __init__(self, terrain=None, keep: int | None = None) -> None:
        self.terrain = terrain  # gait.terrain.Terrain: each step's terrain_height
        self.keep = keep
        self.count = 0  # steps started
        self.steps: list[Step] = []
        self._phase: Phase | None = None
        self._e_touchdown = math.nan

    def sample(self, t: float, phase: Phase, stance_foot_x: float, torso_vx: float, energy_j: float,
               target_speed: float = math.nan) -> None:
        prev, self._phase = self._phase, phase
        if prev is None or phase == prev:
            return
        if phase == Phase.DS:  # touchdown: a new step
            last = self.steps[-1] if self.steps else None
            step = Step(self.count, t, stance_foot_x, target_speed=target_speed,
                        terrain_height=self.terrain.height(stance_foot_x) if self.terrain else 0.0)
            if last is not None:
                last.period = t - last.t
                step.step_length = stance_foot_x - last.stance_foot_x
            self.steps.append(step)
            self.count += 1
            if self.keep is not None and len(self.steps) > self.keep:
                del self.steps[:-self.keep]
            self._e_touchdown = energy_j
        elif not self.steps:
            return  # the first step starts at the first touchdown
        step = self.steps[-1]
        step.energy[phase.name] = energy_j
        if phase == Phase.SS_I:
            step.kick_work_j = energy_j - self._e_touchdown
        elif phase == Phase.SS_II:
            step.midstance_speed = torso_vx

    def complete(self) -> list[Step]:
        """Steps with a midstance speed (the last one may not have reached it)."""
        return [s for s in self.steps if math.isfinite(s.midstance_speed)]


class StopWatch:
    """What a stop did: the stride its last step planned, the touchdowns from the request to standing, and
    how long after the request the torso last moved faster than ``REST_SPEED_MPS``. Fed by the batch
    runner, the graph trial's monitor and ``walker report`` (a gait.planner.StepPlan or a msgs_py
    WalkerPlan: both have ``mode`` and ``stride_m``)."""

    def __init__(self) -> None:
        self.request_s: float | None = None
        self.stride_m = math.nan
        self.touchdowns = 0
        self.standing_s: float | None = None
        self.moving_s: float | None = None  # the last sample faster than REST_SPEED_MPS

    def request(self, t: float) -> None:
        if self.request_s is None:
            self.request_s = t

    def sample(self, t: float, plan, event: Event, torso_vx: float) -> None:
        if self.request_s is None:
            return
        if plan is not None and plan.mode == GaitMode.LAST_STEP:
            self.stride_m = plan.stride_m
        if plan is not None and plan.mode == GaitMode.STAND and self.standing_s is None:
            # through the graph the plan (msgs_py WalkerPlan) may come in before the touchdown's phase
            # message: it carries the stamp of the sample it was planned at
            self.standing_s = getattr(plan, "stamp_s", t)
        if event == Event.TOUCHDOWN and (self.standing_s is None or t <= self.standing_s):
            self.touchdowns += 1
        if abs(torso_vx) > REST_SPEED_MPS:
            self.moving_s = t

    def summary(self) -> dict:
        """``{}`` without a stop request; times in s after the request."""
        if self.request_s is None:
            return {}
        after = lambda t: None if t is None else round(t - self.request_s, 4)  # noqa: E731
        stride = None if math.isnan(self.stride_m) else round(self.stride_m, 4)
        return {"requested_at": round(self.request_s, 4), "stride_m": stride,
                "touchdowns": self.touchdowns, "standing_after_s": after(self.standing_s),
                "at_rest_after_s": after(self.moving_s) if self.standing_s is not None else None}


def steady_speeds(steps: list[Step], skip: int = STEADY_SKIP) -> list[float]:
    """Midstance speeds of the steady steps: after the first ``skip``, those that reached midstance."""
    return [s.midstance_speed for s in steps[skip:] if math.isfinite(s.midstance_speed)]


def mean_sd(values: list[float]) -> tuple[float | None, float | None]:
    """Mean and (population) SD of the finite values; ``(None, None)`` without any."""
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return None, None
    mean = sum(v) / len(v)
    return mean, (sum((x - mean) ** 2 for x in v) / len(v)) ** 0.5
