"""``walker reproduce energy|tracking``: the seed-1 numerical results (two-mass model, Table IV)."""

from __future__ import annotations

import argparse
from pathlib import Path

from gait.params import GaitParams, NumericalSimParams, RobotParams
from gait.trajectory import METHODS
from trials.commands.common import add_json, log, num, reporting, targets
from walker_config import load_yaml, params_file
from walker_config.argtypes import POSITIVE, float_spec

DURATION = float_spec(NumericalSimParams, "duration_s")  # "must be a number > 0"


def _offset(text: str) -> float | str:
    if text in ("auto", "none"):
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--offset takes auto, none or a number in J, got {text!r}"
                                         ) from None


def _options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot-params", type=Path, default=params_file("numerical_robot.yaml"),
                   help="robot YAML (default: %(default)s)")
    p.add_argument("--gait-params", type=Path, default=params_file("numerical_gait.yaml"),
                   help="gait YAML (default: %(default)s)")
    p.add_argument("--sim-params", type=Path, default=params_file("numerical_sim.yaml"),
                   help="simulation YAML (default: %(default)s)")
    p.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS),
                   help="trajectory methods to run (default: all five)")
    add_json(p)
    p.add_argument("--plots", type=Path, metavar="DIR", help="write PNG figures into DIR")
    p.add_argument("--workers", type=int, default=2, help="processes (default: 2)")


def add_parser(sub) -> None:
    rep = sub.add_parser("reproduce", help="reproduce the seed-1 numerical results (two-mass model, "
                         "Table IV)")
    rsub = rep.add_subparsers(dest="experiment", required=True)

    en = rsub.add_parser("energy", help="SS energy variation per swing phase (Fig. 5)")
    _options(en)
    en.add_argument("--speed", type=POSITIVE, default=0.2, help="target speed, m/s (default: 0.2)")
    en.add_argument("--duration", type=DURATION, default=6.0, help="simulated seconds (default: 6)")
    en.set_defaults(run=reporting(_energy))

    tr = rsub.add_parser("tracking", help="midstance speed vs target speed (Fig. 6)")
    _options(tr)
    tr.add_argument("--targets", type=targets, default=targets("0.1:0.5:0.02"),
                    help="START:STOP:STEP or a comma list, m/s (default: 0.1:0.5:0.02)")
    tr.add_argument("--duration", type=DURATION, default=10.0,
                    help="simulated seconds per target (default: 10)")
    tr.add_argument("--offset", type=_offset, default="auto",
                    help="target-energy offset: auto (calibrate at 0.3 m/s, as seed 1 §4.1.2), none (the "
                         "gait file's energy_offset_j) or a value in J (default: auto)")
    tr.set_defaults(run=reporting(_tracking))


def _load(args) -> tuple[RobotParams, GaitParams, NumericalSimParams]:
    robot = load_yaml(RobotParams, args.robot_params)
    gait = load_yaml(GaitParams, args.gait_params)
    gait.validate_against(robot)
    return robot, gait, load_yaml(NumericalSimParams, args.sim_params)


def _energy(args) -> dict:
    from gait.reproduce import energy_experiment

    robot, gait, sim = _load(args)
    report, traces = energy_experiment(robot, gait, sim, args.speed, args.methods, args.duration,
                                       args.workers, log=log)
    if args.plots:
        from trials.plots import plot_energy

        args.plots.mkdir(parents=True, exist_ok=True)
        log(f"wrote {plot_energy(traces, args.plots, args.speed)}")
    if not args.json:
        print(f"SS energy variation at {args.speed} m/s (J; mean over steady single supports)")
        print(f"{'method':15s} " + " ".join(f"{p + ' max-min':>12s} {p + ' |end-beg|':>12s}"
                                            for p in ("I", "II", "III")))
        for method, row in report["methods"].items():
            cells = " ".join(f"{num(row[p]['max_min_J']):>12s} {num(row[p]['end_begin_J']):>12s}"
                             for p in ("I", "II", "III"))
            print(f"{method:15s} {cells}{'  (fell)' if row['fell'] else ''}")
    return report


def _tracking(args) -> dict:
    from gait.reproduce import tracking_experiment

    robot, gait, sim = _load(args)
    report, _ = tracking_experiment(robot, gait, sim, args.targets, args.methods, args.duration,
                                    args.offset, workers=args.workers, log=log)
    if args.plots:
        from trials.plots import plot_tracking

        args.plots.mkdir(parents=True, exist_ok=True)
        log(f"wrote {plot_tracking(report, args.plots)}")
    if not args.json:
        print(f"midstance speed over steady steps; energy offset {report['energy_offset_J']:+.4f} J")
        print(f"{'method':15s} {'target':>7s} {'mean':>8s} {'sd':>8s} {'error':>8s} {'steps':>5s}")
        for r in report["results"]:
            err = None if r["mean"] is None else r["mean"] - r["target"]
            print(f"{r['method']:15s} {r['target']:7.3f} {num(r['mean']):>8s} {num(r['sd']):>8s} "
                  f"{num(err):>8s} {r['steps']:5d}{'  FELL' if r['fell'] else ''}")
    return report
