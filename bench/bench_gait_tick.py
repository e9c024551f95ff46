"""Benchmark: microseconds per call of the per-sample gait/ updates the controller nodes run at 0.5-1 kHz.

No ROS, no MuJoCo: the cores are built as the nodes build them (nodes/state_estimator.py,
nodes/phase_detector.py, nodes/kick_controller.py, nodes/swing_generator.py) from the parameter files
``params/robot.yaml``, ``params/gait.yaml`` and ``params/swing.yaml`` over the gait.params defaults, and fed
two fixed joint samples:

* ``ds``: the standing pose (boom_x 0, boom_z 0.45, pitch 0, hips +-0.33 rad, legs 0, springs 0.01 m):
  double support, the left foot in front;
* ``ss``: a single-support sample near midstance, taken from a batch trial (step 3, phase SS_II, right leg
  standing, left leg swinging).

The state estimator's output feeds the others, as ``/walker/state`` does (nodes/_convert.model_state);
the kick and swing cores run with a WALK plan made from the ``ds`` state. Each case runs ``--number``
calls per repeat; the figure is the best over ``--repeats`` of ``timeit`` per call (the least disturbed
run: this machine is shared and noisy). A figure, not a pass/fail test.

    python bench/bench_gait_tick.py [--number 2000] [--repeats 7] [--json]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import timeit
from collections.abc import Callable
from pathlib import Path

import numpy as np

# the repo root, for a checkout whose editable install predates a package (as tests/conftest.py does)
REPO = Path(__file__).resolve().parents[1]
sys.path.append(str(REPO))

from gait.contact import ContactMonitor, by_leg  # noqa: E402
from gait.controller import KickCore, SwingCore, plan_from  # noqa: E402
from gait.estimator import ModelState, StateEstimator  # noqa: E402
from gait.params import ContactParams, EstimatorParams, GaitParams, RobotParams, SwingParams  # noqa: E402
from gait.phase import Phase, PhaseTracker  # noqa: E402
from gait.planner import StepPlanner  # noqa: E402
from walker_config import from_mapping, param_specs, unwrap_ros_params  # noqa: E402

PARAM_FILES = [REPO / "params" / n for n in ("robot.yaml", "gait.yaml", "swing.yaml")]

STANDING = {
    "position": {"boom_x": 0.0, "boom_z": 0.45, "boom_pitch": 0.0, "left_hip": 0.33, "right_hip": -0.33,
                 "left_leg": 0.0, "right_leg": 0.0, "left_spring": 0.01, "right_spring": 0.01},
    "velocity": dict.fromkeys(("boom_x", "boom_z", "boom_pitch", "left_hip", "right_hip", "left_leg",
                               "right_leg", "left_spring", "right_spring"), 0.0),
    "effort": {"left_hip": 0.0, "right_hip": 0.0, "left_leg": 0.0, "right_leg": 0.0},
}
MIDSTANCE = {  # batch trial, 0.3 m/s, step 3, SS_II: the right leg stands, the left one swings
    "position": {"boom_x": 1.075823, "boom_z": 0.484105, "boom_pitch": 1e-06, "left_hip": 0.412488,
                 "left_leg": -0.056037, "left_spring": -0.000273, "right_hip": -1.3e-05,
                 "right_leg": -0.000956, "right_spring": 0.009542},
    "velocity": {"boom_x": 0.312153, "boom_z": -0.000643, "boom_pitch": -1e-06, "left_hip": 2.583218,
                 "left_leg": 0.20753, "left_spring": 3.9e-05, "right_hip": -0.644548, "right_leg": -3.1e-05,
                 "right_spring": 0.000653},
    "effort": {"left_hip": 0.657105, "right_hip": -0.657105, "left_leg": -1.874215, "right_leg": 95.648478},
}


def load_params() -> tuple[RobotParams, GaitParams, SwingParams, EstimatorParams, ContactParams]:
    """The parameter files over the defaults, each file holding any of the sections (as ``walker trial``
    and ``--params-file`` read them)."""
    import dataclasses

    import yaml

    out = []
    for cls in (RobotParams, GaitParams, SwingParams, EstimatorParams, ContactParams):
        values = dataclasses.asdict(cls())
        names = set(param_specs(cls))
        for f in PARAM_FILES:
            data = unwrap_ros_params(yaml.safe_load(f.read_text()) or {})
            values.update({k: v for k, v in data.items() if k in names})
        out.append(from_mapping(cls, values, "bench"))
    return tuple(out)  # type: ignore[return-value]


def node_state(s: ModelState) -> ModelState:
    """The state as a controller node sees it: through the record's floats (nodes/_convert.model_state)."""
    def vec(v) -> np.ndarray:
        return np.array([float(v[0]), float(v[1])])

    return ModelState(stance_left=s.stance_left, contact_left=s.contact_left, contact_right=s.contact_right,
                      airborne=not (s.contact_left or s.contact_right), p_p=vec(s.p_p), dp_p=vec(s.dp_p),
                      p_a=vec(s.p_a), dp_a=vec(s.dp_a), stance_foot_x=float(s.stance_foot_x),
                      rear_foot_x=float(s.rear_foot_x), stance_spring=float(s.stance_spring),
                      rear_spring=float(s.rear_spring), stance_grf=vec(s.stance_grf),
                      rear_grf=vec(s.rear_grf), hip_z=float(s.hip_z))


def cases() -> dict[str, Callable[[], object]]:
    robot, gait, swing, est, contact = load_params()
    out: dict[str, Callable[[], object]] = {}
    states = {}
    for name, sample in (("ds", STANDING), ("ss", MIDSTANCE)):
        estimator = StateEstimator.from_params(robot, est)
        pos, vel, eff = sample["position"], sample["velocity"], sample["effort"]
        states[name] = node_state(estimator.update(pos, vel, eff))
        out[f"StateEstimator.update [{name}]"] = lambda e=estimator, p=pos, v=vel, f=eff: e.update(p, v, f)
    planner = StepPlanner(robot, gait)
    plan = plan_from(planner, states["ds"], gait.target_speed_mps)
    theta_iii = float(planner.events(gait.target_speed_mps).theta_iii)
    for name, phase in (("ds", Phase.DS), ("ss", Phase.SS_II)):
        s = states[name]
        tracker = PhaseTracker(theta_iii, gait.liftoff_lean_fraction)  # no hold: advance() runs
        tracker.phase = phase
        theta = float(np.arctan2(s.p_p[0], s.p_p[1]))
        out[f"PhaseTracker.update [{name}]"] = lambda tr=tracker, th=theta, d=s.double_support: tr.update(
            1.0, th, d)
        monitor = ContactMonitor(contact)
        forces = by_leg(s.stance_left, s.stance_grf, s.rear_grf)
        out[f"ContactMonitor.update [{name}]"] = lambda m=monitor, ph=phase, s=s, f=forces: m.update(
            1.0, ph, s.stance_left, f, s.hip_z)
        kick = KickCore(robot, gait)
        out[f"KickCore.update [{name}]"] = lambda k=kick, s=s, ph=phase: k.update(s, plan, ph, 0.001, 1)
        core = SwingCore(robot, swing)
        out[f"SwingCore.update [{name}]"] = lambda c=core, s=s, ph=phase: c.update(s, plan, ph)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--number", type=int, default=2000, help="calls per repeat (default: 2000)")
    ap.add_argument("--repeats", type=int, default=7, help="repeats; the best counts (default: 7)")
    ap.add_argument("--json", action="store_true", help="print only the JSON result")
    args = ap.parse_args(argv)
    results = {}
    for name, fn in cases().items():
        fn()  # warm up (and the first sample's one-off work)
        best = min(timeit.repeat(fn, number=args.number, repeat=args.repeats)) / args.number
        results[name] = round(best * 1e6, 2)
    report = {"python": platform.python_version(), "numpy": np.__version__, "number": args.number,
              "repeats": args.repeats, "us_per_call": results}
    if args.json:
        print(json.dumps(report, indent=1))
        return 0
    print(f"Python {report['python']}, numpy {report['numpy']}: best of {args.repeats} x {args.number} calls")
    width = max(map(len, results))
    for name, us in results.items():
        print(f"  {name:<{width}}  {us:8.2f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
