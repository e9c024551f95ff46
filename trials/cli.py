"""The ``walker`` command line.

    walker reproduce energy   [--speed 0.2] [--duration 6] [--methods ...] [--json] [--plots DIR]
    walker reproduce tracking [--targets 0.1:0.5:0.02] [--duration 10] [--offset auto|none|J]
                              [--methods ...] [--json] [--plots DIR]
    walker graph [--composed] [--params-file F ...] [--ros-args ...]

With ``--json`` stdout holds only the JSON document; progress goes to stderr. Exit status: 0 on success,
2 on a usage or parameter error (the message names the file and key).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from gait.params import GaitParams, NumericalSimParams, ParamError, RobotParams, load_yaml
from gait.trajectory import METHODS

PARAMS_DIR = Path(os.environ.get("WALKER_PARAMS_DIR", Path(__file__).resolve().parents[1] / "params"))


def _log(msg: str) -> None:
    print(f"[walker] {msg}", file=sys.stderr, flush=True)


def _targets(text: str) -> list[float]:
    """``a:b:step`` (inclusive) or a comma list."""
    try:
        if ":" in text:
            a, b, step = (float(x) for x in text.split(":"))
            if step <= 0 or b < a:
                raise ValueError
            n = int(round((b - a) / step)) + 1
            return [round(a + k * step, 10) for k in range(n)]
        return [float(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"targets must be START:STOP:STEP or a comma list, got {text!r}"
                                         ) from None


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}")
    return value


def _offset(text: str) -> float | str:
    if text in ("auto", "none"):
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--offset takes auto, none or a number in J, got {text!r}"
                                         ) from None


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="walker", description="intermittent_walker: seed-1 walking "
                                     "controller tools.")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="reproduce the seed-1 numerical results (two-mass model, "
                         "Table IV)")
    rsub = rep.add_subparsers(dest="experiment", required=True)

    def common(p: argparse.ArgumentParser) -> None:
        p.add_argument("--robot-params", type=Path, default=PARAMS_DIR / "numerical_robot.yaml",
                       help="robot YAML (default: %(default)s)")
        p.add_argument("--gait-params", type=Path, default=PARAMS_DIR / "numerical_gait.yaml",
                       help="gait YAML (default: %(default)s)")
        p.add_argument("--sim-params", type=Path, default=PARAMS_DIR / "numerical_sim.yaml",
                       help="simulation YAML (default: %(default)s)")
        p.add_argument("--methods", nargs="+", choices=METHODS, default=list(METHODS),
                       help="trajectory methods to run (default: all five)")
        p.add_argument("--json", action="store_true", help="print only the JSON result on stdout")
        p.add_argument("--plots", type=Path, metavar="DIR", help="write PNG figures into DIR")
        p.add_argument("--workers", type=int, default=2, help="processes (default: 2)")

    en = rsub.add_parser("energy", help="SS energy variation per swing phase (Fig. 5)")
    common(en)
    en.add_argument("--speed", type=_positive, default=0.2, help="target speed, m/s (default: 0.2)")
    en.add_argument("--duration", type=_positive, default=6.0, help="simulated seconds (default: 6)")

    tr = rsub.add_parser("tracking", help="midstance speed vs target speed (Fig. 6)")
    common(tr)
    tr.add_argument("--targets", type=_targets, default=_targets("0.1:0.5:0.02"),
                    help="START:STOP:STEP or a comma list, m/s (default: 0.1:0.5:0.02)")
    tr.add_argument("--duration", type=_positive, default=10.0,
                    help="simulated seconds per target (default: 10)")
    tr.add_argument("--offset", type=_offset, default="auto",
                    help="target-energy offset: auto (calibrate at 0.3 m/s, as seed 1 §4.1.2), none (the "
                         "gait file's energy_offset_j) or a value in J (default: auto)")
    gr = sub.add_parser("graph", help="run the five controller nodes (separate processes, or --composed)")
    gr.add_argument("--composed", action="store_true", help="all nodes in one process, one executor")
    gr.add_argument("--params-file", dest="params_files", type=Path, action="append",
                    help="ROS params file, repeatable (default: params/robot.yaml and params/gait.yaml)")
    gr.epilog = "Everything after --ros-args goes to every node, e.g. --ros-args -p use_sim_time:=true"
    return parser


def _graph(args) -> int:
    from trials.graph import run_composed, run_separate

    files = args.params_files or [PARAMS_DIR / "robot.yaml", PARAMS_DIR / "gait.yaml"]
    for f in files:
        if not f.is_file():
            print(f"walker graph: params file {f} not found", file=sys.stderr)
            return 2
    return run_composed(files, args.ros_args) if args.composed else run_separate(files, args.ros_args)


def _load(args) -> tuple[RobotParams, GaitParams, NumericalSimParams]:
    robot = load_yaml(RobotParams, args.robot_params)
    gait = load_yaml(GaitParams, args.gait_params)
    gait.validate_against(robot)
    return robot, gait, load_yaml(NumericalSimParams, args.sim_params)


def _energy(args) -> dict:
    from gait.reproduce import energy_experiment

    robot, gait, sim = _load(args)
    report, traces = energy_experiment(robot, gait, sim, args.speed, args.methods, args.duration,
                                       args.workers, log=_log)
    if args.plots:
        from trials.plots import plot_energy

        args.plots.mkdir(parents=True, exist_ok=True)
        _log(f"wrote {plot_energy(traces, args.plots, args.speed)}")
    if not args.json:
        print(f"SS energy variation at {args.speed} m/s (J; mean over steady single supports)")
        print(f"{'method':15s} " + " ".join(f"{p + ' max-min':>12s} {p + ' |end-beg|':>12s}"
                                            for p in ("I", "II", "III")))
        for method, row in report["methods"].items():
            cells = " ".join(f"{_num(row[p]['max_min_J']):>12s} {_num(row[p]['end_begin_J']):>12s}"
                             for p in ("I", "II", "III"))
            print(f"{method:15s} {cells}{'  (fell)' if row['fell'] else ''}")
    return report


def _tracking(args) -> dict:
    from gait.reproduce import tracking_experiment

    robot, gait, sim = _load(args)
    report, _ = tracking_experiment(robot, gait, sim, args.targets, args.methods, args.duration,
                                    args.offset, workers=args.workers, log=_log)
    if args.plots:
        from trials.plots import plot_tracking

        args.plots.mkdir(parents=True, exist_ok=True)
        _log(f"wrote {plot_tracking(report, args.plots)}")
    if not args.json:
        print(f"midstance speed over steady steps; energy offset {report['energy_offset_J']:+.4f} J")
        print(f"{'method':15s} {'target':>7s} {'mean':>8s} {'sd':>8s} {'error':>8s} {'steps':>5s}")
        for r in report["results"]:
            err = None if r["mean"] is None else r["mean"] - r["target"]
            print(f"{r['method']:15s} {r['target']:7.3f} {_num(r['mean']):>8s} {_num(r['sd']):>8s} "
                  f"{_num(err):>8s} {r['steps']:5d}{'  FELL' if r['fell'] else ''}")
    return report


def _num(x) -> str:
    return "-" if x is None else f"{x:.4f}"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:  # ROS arguments are the nodes', not ours: split them off before parsing
        cut = argv.index("--ros-args")
        argv, ros_args = argv[:cut], argv[cut + 1:]
    args = build_parser().parse_args(argv)
    args.ros_args = ros_args
    if args.command == "graph":
        return _graph(args)
    t0 = time.perf_counter()
    try:
        if args.command == "reproduce":
            report = _energy(args) if args.experiment == "energy" else _tracking(args)
    except ParamError as err:
        print(f"walker: parameter error: {err}", file=sys.stderr)
        return 2
    _log(f"done in {time.perf_counter() - t0:.1f} s")
    if args.json:
        report["wall_s"] = round(time.perf_counter() - t0, 3)
        json.dump(report, sys.stdout, indent=1)
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
