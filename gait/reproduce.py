"""Seed 1's numerical experiments (§4.1): the SS energy comparison (Fig. 5) and the speed sweep (Fig. 6).

Pure functions returning plain dicts (the ``walker reproduce`` JSON); plotting lives in ``trials``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .params import GaitParams, NumericalSimParams, RobotParams
from .phase import Phase
from .trajectory import METHODS, PHASE_NAMES, PROPOSED_METHODS
from .twomass import SimResult, TwoMassSim

__all__ = ["calibrate_offset", "energy_experiment", "phase_energy_variation", "tracking_experiment"]

Log = Callable[[str], None]


def _quiet(_msg: str) -> None:
    pass


def phase_energy_variation(result: SimResult, skip_steps: int = 2) -> dict[str, dict[str, float]]:
    """Per swing phase, the mean over single supports (after ``skip_steps``) of the energy's
    max - min and |end - begin| (J). Needs a recorded trace."""
    tr = result.trace
    phase, energy = tr["phase"], tr["energy"]
    bounds = np.flatnonzero(np.diff(phase)) + 1
    segments = np.split(np.arange(len(phase)), bounds)
    per_phase: dict[str, list[tuple[float, float]]] = {name: [] for name in PHASE_NAMES}
    seen_ss = 0
    # drop the partial first segment, and the last unless it ended in a fall
    for seg in segments[1:] if result.fell else segments[1:-1]:
        ph = int(phase[seg[0]])
        if ph == Phase.SS_I:
            seen_ss += 1
        if ph == Phase.DS or seen_ss <= skip_steps or len(seg) < 3:
            continue
        e = energy[seg[1:-1]]  # the switching samples belong to both neighbours
        per_phase[PHASE_NAMES[ph - 1]].append((float(e.max() - e.min()), float(abs(e[-1] - e[0]))))
    out = {}
    for name, vals in per_phase.items():
        arr = np.array(vals)
        out[name] = {"max_min_J": float(np.mean(arr[:, 0])) if vals else None,
                     "end_begin_J": float(np.mean(arr[:, 1])) if vals else None, "supports": len(vals)}
    return out


def _energy_one(args) -> tuple[str, dict]:
    robot, gait, sim, method, speed, duration = args
    res = TwoMassSim(robot, gait, sim, [speed], method, record=True).run(duration)[0]
    # the comparisons may fall within a step or two: keep every single support they made
    variation = phase_energy_variation(res, skip_steps=2 if method in PROPOSED_METHODS else 0)
    summary = {"fell": res.fell, "steps": len(res.steps), **variation}
    return method, {"summary": summary, "trace": res.trace}


def energy_experiment(robot: RobotParams, gait: GaitParams, sim: NumericalSimParams, speed: float = 0.2,
                      methods: Sequence[str] = METHODS, duration_s: float = 6.0, workers: int = 2,
                      log: Log = _quiet) -> tuple[dict, dict[str, dict]]:
    """Fig. 5: SS energy variation per phase for each method at ``speed``. Returns (json, traces)."""
    jobs = [(robot, gait, sim, m, speed, duration_s) for m in methods]
    out: dict[str, dict] = {}
    traces: dict[str, dict] = {}
    for method, res in _map(_energy_one, jobs, workers):
        log(f"energy: {method} done ({res['summary']['steps']} steps)")
        out[method] = {k: v for k, v in res["summary"].items() if k in PHASE_NAMES}
        out[method]["fell"] = res["summary"]["fell"]
        out[method]["steps"] = res["summary"]["steps"]
        traces[method] = res["trace"]
    return {"target_speed": speed, "methods": out}, traces


def _sweep_one(args) -> list[SimResult]:
    robot, gait, sim, method, targets, duration, offset = args
    return TwoMassSim(robot, gait, sim, targets, method, energy_offset_j=offset).run(duration)


def calibrate_offset(robot: RobotParams, gait: GaitParams, sim: NumericalSimParams, method: str,
                     at_speed: float = 0.3, duration_s: float = 8.0, iterations: int = 3) -> float:
    """The constant target-energy offset (J) that makes the mean midstance speed at ``at_speed`` equal
    the target (seed 1 §4.1.2 does this once, for all methods). Secant iterations on the offset."""
    def error(offset: float) -> float:
        res = TwoMassSim(robot, gait, sim, [at_speed], method, energy_offset_j=offset).run(duration_s)[0]
        v = res.steady_speeds()
        return float(np.mean(v) - at_speed) if len(v) and not res.fell else float("nan")

    mass = robot.m_p_kg + robot.m_a_kg
    x0, e0 = 0.0, error(0.0)
    if not np.isfinite(e0):
        return 0.0
    x1 = -mass * at_speed * e0  # dE ~ m v dv
    for _ in range(iterations):
        e1 = error(x1)
        if not np.isfinite(e1) or abs(e1) < 2e-4 or e1 == e0:
            break
        x0, e0, x1 = x1, e1, x1 - e1 * (x1 - x0) / (e1 - e0)
    return float(x1)


def tracking_experiment(robot: RobotParams, gait: GaitParams, sim: NumericalSimParams,
                        targets: Sequence[float], methods: Sequence[str] = METHODS,
                        duration_s: float = 10.0, offset: float | str = "auto",
                        calibrate_method: str = "condition_2", workers: int = 2, log: Log = _quiet
                        ) -> tuple[dict, dict[str, list[SimResult]]]:
    """Fig. 6: for each method and target, mean/SD midstance speed over the steady steps and falls.

    ``offset``: ``"auto"`` calibrates one energy offset at 0.3 m/s with ``calibrate_method`` and uses it for
    every method (as the paper did), ``"none"`` uses the params' value, a number is used as given.
    """
    if offset == "auto":
        off = calibrate_offset(robot, gait, sim, calibrate_method)
        log(f"tracking: energy offset calibrated at 0.3 m/s ({calibrate_method}): {off:+.4f} J")
    elif offset == "none":
        off = gait.energy_offset_j
    else:
        off = float(offset)
    gait = dataclasses.replace(gait, energy_offset_j=off)
    jobs = [(robot, gait, sim, m, list(targets), duration_s, off) for m in methods]
    rows, runs = [], {}
    for method, results in zip(methods, _map(_sweep_one, jobs, workers), strict=True):
        log(f"tracking: {method} done")
        runs[method] = results
        for r in results:
            v = r.steady_speeds()
            rows.append({"method": method, "target": round(r.target_speed, 6),
                         "mean": float(np.mean(v)) if len(v) else None,
                         "sd": float(np.std(v)) if len(v) else None,
                         "steps": len(r.steps), "fell": r.fell})
    return {"energy_offset_J": off, "offset_mode": str(offset), "duration_s": duration_s,
            "results": rows}, runs


def _map(fn, jobs, workers: int):
    if workers <= 1 or len(jobs) <= 1:
        return [fn(j) for j in jobs]
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs))) as pool:
        return list(pool.map(fn, jobs))
