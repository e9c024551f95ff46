"""``walker compare``: the intermittent controller against a continuous-feedback baseline on the same robot
and simulator, at the same target speeds (issue 22 item 6): cost of transport (mechanical and an
electrical estimate, gait.energetics), speed error, peak efforts and the controller's CPU time per tick.

The baseline is a parameter overlay, not other code: ``params/continuous.yaml`` turns the kick (15) off
and gives the stance hip a continuous energy regulator through all of single support
(gait.controller.SwingCore, ``stance_energy_gain_nm_per_j``). Everything else is shared: the estimator,
the step planner and its target (14) with E15-E16, the swing on (10), the step-to-step adaptation (E17).
So the comparison isolates the one thing the seed changes: where and when the energy goes in -- a kick of
the rear leg in double support and zero input in single support, or hip torque all through single support.

Each trial is a batch trial (trials.batch, the nodes' code without ROS). The meter reads the simulator's
joints (the truth) at every physics step (0.5 ms), not every control period: the leg servo's carriage mode
(~1350 rad/s) and the touchdown force spikes are faster than 1 ms, and metered at 1 kHz -- as a bag's
``/joint_states`` are -- the legs' work comes out ~4 % low and their peak force about half (the hips'
work within 1 %; tests/test_energetics.py).
The figures cover whole steps: from the touchdown of step ``skip`` to the last touchdown.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from pathlib import Path

from gait.energetics import EnergyMeter, Motor, Totals
from gait.phase import DS
from gait.terrain import Terrain
from sim_bridge.sim import WalkerSim

HIPS = ("left_hip", "right_hip")
LEGS = ("left_leg", "right_leg")
CONTROLLERS = ("intermittent", "continuous")
BASELINE_PARAMS = "continuous.yaml"

__all__ = ["BASELINE_PARAMS", "CONTROLLERS", "MeteredSim", "compare", "measure", "measure_graph"]


class MeteredSim(WalkerSim):
    """The simulator with ``meter`` fed the joints (the truth) after every physics step. The physics is the
    plain simulator's: ``step(n)`` is ``n`` single steps either way."""

    def __init__(self, meter: EnergyMeter, **kwargs):
        super().__init__(**kwargs)
        self.meter = meter
        s = self.sensors()
        meter.sample(s.time_s, s.position, s.velocity, s.effort)

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            super().step(1)
            s = self.sensors()
            self.meter.sample(s.time_s, s.position, s.velocity, s.effort)


def _speed_row(result, target: float, skip: int) -> dict:
    """A trial's speed figures from step ``skip`` on (the part of a row both ways of measuring share)."""
    speeds = [s.midstance_speed for s in result.complete()[skip:]]
    return {"target_speed": target, "fell": result.fell, "fall_reason": result.fall_reason or None,
            "steps": len(speeds), "mean_error": statistics.fmean(speeds) - target if speeds else None,
            "sd": statistics.pstdev(speeds) if len(speeds) > 1 else None}


def _with_energetics(row: dict, summary: dict | None) -> dict:
    """``row`` with the cost figures of an energetics ``summary`` (gait.energetics.Totals.summary's shape),
    all ``None`` without one (a fall, too few steps)."""
    if not summary:
        return {**row, "energetics": None, "cot_mechanical": None, "cot_electrical": None,
                "peak_hip_torque_nm": None, "peak_leg_force_n": None}
    peaks = {j: d["peak_effort"] for j, d in summary["joints"].items()}
    return {**row, "cot_mechanical": summary["cot_mechanical"], "cot_electrical": summary["cot_electrical"],
            "peak_hip_torque_nm": max(peaks[j] for j in HIPS),
            "peak_leg_force_n": max(peaks[j] for j in LEGS), "energetics": summary}


def measure(robot, gait, swing, contact, *, duration_s: float, skip: int,
            motors: dict[str, Motor] | None = None) -> dict:
    """One batch trial at ``gait.target_speed_mps``, metered: its figures over steps ``skip`` on (the
    module docstring). A trial that falls, or has no whole step after ``skip``, has ``fell`` or
    ``steps`` say so and NaN-free ``None`` figures."""
    from trials.batch import run_trial

    meter = EnergyMeter(HIPS + LEGS, motors)
    touchdowns: list[Totals] = []
    last_phase = [None]

    def on_tick(tick, sim) -> None:
        if tick.phase == DS and last_phase[0] not in (None, DS):
            if len(touchdowns) == skip:
                meter.reset_peaks()  # the window's peaks: not the start push's
            touchdowns.append(meter.totals())
        last_phase[0] = tick.phase

    sim = MeteredSim(meter, keyframe="ready", terrain=Terrain.parse(gait.terrain))
    result = run_trial(robot, gait, swing, duration_s=duration_s, contact=contact, on_tick=on_tick, sim=sim)
    row = {**_speed_row(result, gait.target_speed_mps, skip),
           "controller_us_per_tick": (1e6 * result.controller_cpu_s / result.controller_ticks
                                      if result.controller_ticks else None)}
    if result.fell or len(touchdowns) < skip + 2:
        return _with_energetics(row, None)
    window = touchdowns[-1].since(touchdowns[skip])
    return _with_energetics(row, window.summary(robot.total_mass_kg, robot.g_mps2))


def _measure_job(job) -> dict:
    name, files, speed, duration_s, skip, motors = job
    import dataclasses

    from trials.commands.common import load_walking_params

    robot, gait, swing, contact = load_walking_params(files)
    gait = dataclasses.replace(gait, target_speed_mps=speed)
    return {"controller": name, **measure(robot, gait, swing, contact, duration_s=duration_s, skip=skip,
                                          motors=motors)}


def measure_graph(name: str, files: Sequence[Path], speed: float, *, duration_s: float, skip: int,
                  out: Path, log, motors: dict[str, Motor] | None = None) -> dict:
    """One recorded trial through the node graph (separate processes, lockstep: trials.trial) and its
    figures from the bag, as :func:`measure` gives them: the report's energetics (gait.energetics on the
    bag's 1 kHz ``/joint_states``, from the touchdown of step ``skip``) and the midstance speeds from step
    ``skip``. The controllers' CPU time is not measured through the graph (``None``)."""
    import dataclasses

    from trials.commands.common import load_walking_params
    from trials.report import energetics, summarize
    from trials.trial import GraphTrialConfig, run_graph_trial
    from walker_config import params_file

    robot, gait, swing, _ = load_walking_params(files)
    gait = dataclasses.replace(gait, target_speed_mps=speed)
    bag = out / f"{name}_{speed:g}" / "bag"
    info = {"robot": "sim", "target_speed": speed, "duration_s": duration_s, "mode": "separate lockstep",
            "params": {"robot": dataclasses.asdict(robot), "gait": dataclasses.asdict(gait),
                       "swing": dataclasses.asdict(swing)}}
    cfg = GraphTrialConfig(speed, duration_s, params_files=list(files), sim_params=params_file("sim.yaml"),
                           record=bag, info=info)
    log(f"{name} at {speed:g} m/s through the graph: {bag}")
    result = run_graph_trial(cfg, log, lambda step: None)
    _, rec = summarize(bag)
    row = {"controller": name, **_speed_row(result, speed, skip), "controller_us_per_tick": None,
           "bag": str(bag)}
    return _with_energetics(row, None if result.fell else energetics(rec, result.steps, robot, skip=skip,
                                                                      motors=motors))


def compare(files: Sequence[Path], baseline_files: Sequence[Path], speeds: Sequence[float], *,
            duration_s: float, skip: int, motors: dict[str, Motor] | None, workers: int = 1,
            graph_out: Path | None = None, log=None) -> dict:
    """Both controllers at every speed, on ``workers`` processes (or, with ``graph_out``, one recorded trial
    after the other through the node graph, their bags under ``graph_out``): the ``walker compare --json``
    document (README, "walker compare")."""
    import dataclasses
    from concurrent.futures import ProcessPoolExecutor

    from trials.commands.common import load_walking_params

    params = dict(zip(CONTROLLERS, (list(files), [*files, *baseline_files]), strict=True))
    for f in params.values():
        load_walking_params(f)  # a bad file or key is named now, not in a worker
    jobs = [(name, f, v, duration_s, skip, motors) for name, f in params.items() for v in speeds]
    if graph_out is not None:
        rows = [measure_graph(name, f, v, duration_s=duration_s, skip=skip, out=graph_out,
                              log=log or (lambda msg: None), motors=motors) for name, f, v, *_ in jobs]
    elif workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            rows = list(pool.map(_measure_job, jobs))
    else:
        rows = [_measure_job(job) for job in jobs]
    return {"speeds": list(speeds), "duration_s": duration_s, "skip": skip,
            "through": "graph" if graph_out is not None else "batch",
            "params_files": {name: [str(x) for x in f] for name, f in params.items()},
            "motors": {j: dataclasses.asdict(m) for j, m in (motors or {}).items()},
            "rows": rows, "ratios": _ratios(rows)}


def _ratios(rows: list[dict]) -> list[dict]:
    """Per speed, intermittent / continuous of the cost figures (None where either is missing)."""
    by = {(r["controller"], r["target_speed"]): r for r in rows}
    out = []
    for (name, v), r in by.items():
        if name != "intermittent" or ("continuous", v) not in by:
            continue
        b = by[("continuous", v)]
        out.append({"target_speed": v, **{k: _ratio(r[k], b[k]) for k in (
            "cot_mechanical", "cot_electrical", "peak_hip_torque_nm", "peak_leg_force_n",
            "controller_us_per_tick")}})
    return out


def _ratio(a, b):
    return a / b if a is not None and b and math.isfinite(a) and math.isfinite(b) else None
