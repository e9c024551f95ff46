"""The ``walker`` command line.

    walker reproduce energy   [--speed 0.2] [--duration 6] [--methods ...] [--json] [--plots DIR]
    walker reproduce tracking [--targets 0.1:0.5:0.02] [--duration 10] [--offset auto|none|J]
                              [--methods ...] [--json] [--plots DIR]
    walker graph [--composed] [--params-file F ...] [--ros-args ...]
    walker trial --robot sim [--speed 0.3] [--duration 20] [--push T:F[:D] | @STEP:F[:D] ...]
                 [--speed-at T:V ...] [--step-length T:L ...] [--floor-friction MU] [--composed] [--realtime]
                 [--batch] [--no-record] [--out DIR] [--json]
    walker record [--out DIR] [--topics T ...] [--ros-args ...]
    walker report BAG [--out DIR] [--json]
    walker can [--emulate] [--json] scan | status | enable | disable | zero J | jog J --by D | monitor
               | bus-load
    walker sweep [--targets 0.1:0.5:0.05] [--duration 20] [--workers 2] [--out DIR] [--json]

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

from gait.params import GaitParams, NumericalSimParams, RobotParams
from gait.steps import mean_sd, steady_speeds
from gait.trajectory import METHODS
from walker_config import DEFAULT_PARAMS, ParamError, load_yaml, params_file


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


def _nonnegative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text!r}")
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
        p.add_argument("--robot-params", type=Path, default=params_file("numerical_robot.yaml"),
                       help="robot YAML (default: %(default)s)")
        p.add_argument("--gait-params", type=Path, default=params_file("numerical_gait.yaml"),
                       help="gait YAML (default: %(default)s)")
        p.add_argument("--sim-params", type=Path, default=params_file("numerical_sim.yaml"),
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
    gr.add_argument("--no-intra-process", dest="intra_process", action="store_false",
                    help="with --composed: the nodes exchange the walker topics over DDS, as separate "
                         "processes do, instead of in-process (walker_ros/intra.py)")
    gr.add_argument("--params-file", dest="params_files", type=Path, action="append",
                    help="ROS params file, repeatable (default: params/robot.yaml, gait.yaml, swing.yaml)")
    gr.epilog = "Everything after --ros-args goes to every node, e.g. --ros-args -p use_sim_time:=true"

    def walking(p: argparse.ArgumentParser) -> None:
        p.add_argument("--duration", type=_positive, default=20.0, help="simulated seconds (default: 20)")
        p.add_argument("--params-file", dest="params_files", type=Path, action="append",
                       help="ROS params file, repeatable (default: params/robot.yaml, params/gait.yaml, "
                            "params/swing.yaml)")
        p.add_argument("--json", action="store_true", help="print only the JSON result on stdout")

    tri = sub.add_parser("trial", help="a walking trial: the MuJoCo robot through the node graph (or "
                         "--batch: the same controller code without ROS)")
    tri.add_argument("--robot", choices=("sim", "can-emulated"), default="sim",
                     help="sim: the MuJoCo sim bridge; can-emulated: the CAN hardware bridge on virtual "
                          "buses against the motor emulator driving the MuJoCo robot (CAN-in-the-loop) "
                          "(default: sim)")
    tri.add_argument("--speed", type=_speed, default=0.3, help="target speed, m/s (default: 0.3)")
    walking(tri)
    tri.add_argument("--push", dest="pushes", type=_push, action="append", default=[],
                     metavar="T:F[:D]|@STEP:F[:D]",
                     help="push the torso with F N (+ forward) at sim time T s, or at the midstance of step "
                          "STEP, for D s (default 0.15); repeatable")
    tri.add_argument("--speed-at", dest="speed_schedule", type=_speed_at, action="append", default=[],
                     metavar="T:V", help="publish /cmd_vel V m/s at sim time T s; repeatable")
    tri.add_argument("--step-length", dest="stride_schedule", type=_step_length, action="append", default=[],
                     metavar="T:L", help="from sim time T s, steps of stride L m (seed 2's step-to-step "
                                         "command, /walker/step_length); repeatable")
    tri.add_argument("--floor-friction", type=_positive, metavar="MU",
                     help="sliding friction of the sim floor (default: the model's 1.0), also the contact "
                          "monitor's friction_mu (the sim bridge's floor_friction, the phase detector's "
                          "friction_mu)")
    tri.add_argument("--start", choices=("push", "standing"), default="push",
                     help="push: from the ready pose with the start push (the default); standing: from the "
                          "standing pose, the energy planner's ~/start at sim time 0.5 s (the rear leg "
                          "turns the hip forward, then the robot falls into the gait)")
    tri.add_argument("--stop-at", type=_nonnegative, metavar="T",
                     help="call the energy planner's ~/stop at sim time T s: the last step's stride from "
                          "foot-placement estimation (seed 2 B.10), then standing; the summary adds "
                          "stopped, final_speed and stop")
    tri.add_argument("--terrain", default="flat", metavar="flat|stairs:H:N",
                     help="the ground: flat, or stairs:H:N -- N steps of H m up (the first riser at 1.2 m, "
                          "treads 0.6 m), a landing, N steps down; the sim's scene and the energy planner's "
                          "terrain hint (seed 2 §4) (default: flat)")
    tri.add_argument("--composed", action="store_true", help="the five nodes in one process")
    tri.add_argument("--realtime", action="store_true", help="wall-paced sim instead of lockstep")
    tri.add_argument("--batch", action="store_true", help="no ROS: gait.controller against the simulator")
    tri.add_argument("--no-record", dest="record", action="store_false",
                     help="no bag and no report (through the graph a trial records both by default)")
    tri.add_argument("--out", type=Path, metavar="DIR",
                     help="trial directory: trial.json, bag/ and report/ (default: out/trials/<date>_<time>)")

    sw = sub.add_parser("sweep", help="speed sweep without ROS (seed 1 Fig 8a): the controller against the "
                        "simulator, one trial per target")
    sw.add_argument("--targets", type=_targets, default=_targets("0.1:0.5:0.05"),
                    help="START:STOP:STEP or a comma list, m/s (default: 0.1:0.5:0.05)")
    sw.add_argument("--workers", type=int, default=2, help="processes (default: 2)")
    walking(sw)
    sw.add_argument("--out", type=Path, metavar="DIR", help="also write DIR/sweep.json")

    rec = sub.add_parser("record", help="record the walker topics into a rosbag2 bag (MCAP) until Ctrl-C")
    rec.add_argument("--out", type=Path, metavar="DIR", help="bag directory (default: bags/walker_<time>)")
    rec.add_argument("--topics", nargs="+", metavar="T", help="topics (default: every walker topic)")
    rec.epilog = "Everything after --ros-args goes to the recorder node, e.g. -p split_size_mb:=500"

    from hardware_bridge.cli import add_parser as add_can_parser

    add_can_parser(sub)

    for kind, what in (("stop", "stop walking: the step planned at the next touchdown is the last (its "
                                "stride from foot-placement estimation, seed 2 B.10), then the robot stands"),
                       ("start", "start walking from standing (the rear leg turns the hip over the front "
                                 "foot, then the robot falls into the gait)")):
        g = sub.add_parser(kind, help=f"{what}: calls the energy planner's ~/{kind} (std_srvs/Trigger)",
                           description=f"{what[0].upper()}{what[1:]}. Calls the energy planner's ~/{kind} "
                                       "(std_srvs/Trigger); exit 0 accepted, 1 refused, 2 no answer.")
        g.add_argument("--node", default="/energy_planner", help="the energy planner's node name "
                       "(default: %(default)s)")
        g.add_argument("--timeout", type=_positive, default=5.0, help="seconds to wait for the service "
                       "(default: 5)")
        g.add_argument("--json", action="store_true", help='print only {"service", "success", "message"}')

    rep = sub.add_parser("report", help="plots and a summary of a trial from its bag")
    rep.add_argument("bag", type=Path, help="bag directory (or an .mcap file)")
    rep.add_argument("--out", type=Path, metavar="DIR", help="output directory (default: BAG_report)")
    rep.add_argument("--json", action="store_true", help="print only the summary JSON on stdout")
    return parser


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 <= value <= 2.0:
        raise argparse.ArgumentTypeError(f"speed must be a number in [0, 2] m/s, got {text!r}")
    return value


def _push(text: str):
    from trials.batch import parse_push

    try:
        return parse_push(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _step_length(text: str) -> tuple[float, float]:
    try:
        t, length = (float(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--step-length takes T:L (s, m), got {text!r}") from None
    if not (t >= 0 and length > 0):
        raise argparse.ArgumentTypeError(f"--step-length {text}: T must be >= 0 s and L > 0 m")
    return t, length


def _speed_at(text: str) -> tuple[float, float]:
    try:
        t, v = text.split(":")
        return float(t), _speed(v)
    except (ValueError, argparse.ArgumentTypeError):
        raise argparse.ArgumentTypeError(f"--speed-at takes T:V (s, m/s), got {text!r}") from None


def _walking_params(args):
    from gait.params import ContactParams, SwingParams

    files = args.params_files or [params_file(n) for n in DEFAULT_PARAMS]
    for f in files:
        if not f.is_file():
            raise ParamError(f"params file {f} not found")
    robot, gait, swing, contact = RobotParams(), GaitParams(), SwingParams(), ContactParams()
    for f in files:  # each file may hold any of the sections; later files win, as with --params-file
        robot = _merge(robot, f)
        gait = _merge(gait, f)
        swing = _merge(swing, f)
        contact = _merge(contact, f)
    gait.validate_against(robot)
    return files, robot, gait, swing, contact


def _merge(current, path: Path):
    import dataclasses

    import yaml

    from walker_config import from_mapping, param_specs, unwrap_ros_params

    data = unwrap_ros_params(yaml.safe_load(path.read_text()) or {})
    names = set(param_specs(type(current)))
    mine = {k: v for k, v in data.items() if k in names}
    if not mine:
        return current
    return from_mapping(type(current), {**dataclasses.asdict(current), **mine}, str(path))


def _trial(args) -> dict:
    import dataclasses

    files, robot, gait, swing, contact = _walking_params(args)
    if args.floor_friction is not None:  # the monitor's cone (A.10) is the floor's
        contact = dataclasses.replace(contact, friction_mu=args.floor_friction)
    args.out = args.out or Path("out") / "trials" / time.strftime("%Y%m%d_%H%M%S")
    if (args.out / "bag").exists():
        raise ParamError(f"--out {args.out}: it already holds a bag (choose another directory)")
    from gait.terrain import Terrain

    Terrain.parse(args.terrain)  # a malformed --terrain is a parameter error before anything runs
    gait = dataclasses.replace(gait, target_speed_mps=args.speed, terrain=args.terrain)
    from gait.planner import StepPlanner

    planner = StepPlanner(robot, gait)
    for _, stride in args.stride_schedule:  # refuse a stride the robot cannot take before anything runs
        planner.stride_gait(stride)

    def progress(step) -> None:
        _log(f"step {step.index:3d}  t {step.t:7.3f} s  midstance {step.midstance_speed:6.3f} m/s  "
             f"length {step.step_length:6.3f} m  period {step.period:5.3f} s")

    if args.batch and args.robot != "sim":
        raise ParamError(f"--batch runs the ROS-free simulator: it has no --robot {args.robot}")
    if args.start == "standing" and args.robot != "sim":
        raise ParamError(f"--start standing: the {args.robot} robot starts hanging in its harness; only the "
                         f"sim starts from the standing pose")
    if args.terrain != "flat" and args.robot != "sim":
        raise ParamError(f"--terrain {args.terrain}: the {args.robot} robot's emulated plant has a flat "
                         f"floor")
    if args.stop_at is not None and args.stop_at >= args.duration:
        raise ParamError(f"--stop-at {args.stop_at}: not before the end of the trial (--duration "
                         f"{args.duration})")
    if args.batch:
        from trials.batch import run_trial

        result = run_trial(robot, gait, swing, duration_s=args.duration, pushes=args.pushes,
                           speed_schedule=args.speed_schedule, stride_schedule=args.stride_schedule,
                           on_step=progress, contact=contact,
                           floor_friction=args.floor_friction, start=args.start, stop_at_s=args.stop_at)
        mode = "batch"
    else:
        from trials.trial import GraphTrialConfig, run_graph_trial

        mode = ("composed" if args.composed else "separate") + (" realtime" if args.realtime else " lockstep")
        info = {"robot": args.robot, "target_speed": args.speed, "duration_s": args.duration, "mode": mode,
                "floor_friction": args.floor_friction, "start": args.start, "stop_at": args.stop_at,
                "terrain": args.terrain,
                "speed_schedule": [list(x) for x in args.speed_schedule],
                "step_length_schedule": [list(x) for x in args.stride_schedule],
                "pushes": [p.as_dict() for p in args.pushes],
                "params": {"robot": dataclasses.asdict(robot), "gait": dataclasses.asdict(gait),
                           "swing": dataclasses.asdict(swing)}}
        bag = args.out / "bag" if args.record else None
        cfg = GraphTrialConfig(args.speed, args.duration, args.pushes, args.speed_schedule, args.composed,
                               args.realtime, files, params_file("sim.yaml"), record=bag, info=info,
                               robot=args.robot, floor_friction=args.floor_friction,
                               stride_schedule=args.stride_schedule, start=args.start,
                               stop_at_s=args.stop_at, terrain=args.terrain)
        result = run_graph_trial(cfg, _log, progress)
    report = result.as_dict()
    if not args.batch and args.record:
        from trials.report import report as write_report

        _log(f"bag: {bag}")
        _, written = write_report(bag, args.out / "report")
        report.update(bag=str(bag), report=str(args.out / "report"))
        _log(f"report: {args.out / 'report'} ({len(written)} files)")
    mean, sd = mean_sd(steady_speeds(result.steps))
    report.update(robot=args.robot, mode=mode, steady_mean_speed=mean, steady_sd_speed=sd,
                  real_time_factor=round(result.sim_s / result.wall_s, 3) if result.wall_s else None)
    if not args.json:
        print(f"{mode} trial at {args.speed} m/s: {len(result.steps)} steps in {result.sim_s:.2f} s sim, "
              f"{result.wall_s:.1f} s wall (RTF {report['real_time_factor']}); steady midstance speed "
              f"{_num(mean)} ± {_num(sd)} m/s; swing CoM RMS {_num(result.swing_rms_m)} m"
              + (f"; FELL: {result.fall_reason}" if result.fell else "")
              + (f"; stopped {result.stopped}, final speed {_num(result.final_speed)} m/s"
                 if args.stop_at is not None else "")
              + (f"; {len(report.get('contact_events') or [])} contact event(s)"
                 if report.get("contact_events") else ""))
    return report


def _gait_request(args) -> int:
    """``walker stop`` / ``walker start``: one call of the energy planner's service. Exit 0 when it was
    accepted, 1 when refused (already standing / walking), 2 when nobody answers."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    service = f"{args.node.rstrip('/')}/{args.command}"
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node(f"walker_{args.command}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        client = node.create_client(Trigger, service)
        if not client.wait_for_service(timeout_sec=args.timeout):
            print(f"walker {args.command}: no {service} service within {args.timeout:g} s (is the "
                  f"energy_planner running, with this ROS_DOMAIN_ID?)", file=sys.stderr)
            return 2
        future = client.call_async(Trigger.Request())
        executor.spin_until_future_complete(future, timeout_sec=args.timeout)
        if not future.done() or future.result() is None:
            print(f"walker {args.command}: {service} did not answer within {args.timeout:g} s",
                  file=sys.stderr)
            return 2
        res = future.result()
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    if args.json:
        print(json.dumps({"service": service, "success": bool(res.success), "message": res.message}))
    else:
        print(f"{service}: {'accepted' if res.success else 'refused'}: {res.message}")
    return 0 if res.success else 1


def _record(args) -> int:
    from trials.recorder import main as recorder_main

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ros = ["--ros-args"]
    if args.out:
        ros += ["-p", f"out:={args.out}"]
    if args.topics:
        ros += ["-p", f"topics:={','.join(args.topics)}"]
    return recorder_main(["walker-record", *ros, *args.ros_args])


def _report(args) -> dict:
    from trials.report import report as write_report

    try:
        summary, written = write_report(args.bag, args.out)
    except FileNotFoundError as err:
        raise ParamError(str(err)) from err
    for path in written:
        _log(f"wrote {path}")
    if not args.json:
        print((written[-1]).read_text(), end="")
    return summary


def _sweep_one(job):
    from trials.batch import run_trial

    robot, gait, swing, duration = job
    return run_trial(robot, gait, swing, duration_s=duration)


def _sweep(args) -> dict:
    import dataclasses
    from concurrent.futures import ProcessPoolExecutor

    _, robot, gait, swing, _ = _walking_params(args)
    jobs = [(robot, dataclasses.replace(gait, target_speed_mps=v), swing, args.duration)
            for v in args.targets]
    _log(f"{len(jobs)} trials of {args.duration} s on {args.workers} worker(s)")
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        results = list(pool.map(_sweep_one, jobs))
    rows = []
    for v, r in zip(args.targets, results, strict=True):
        mean, sd = mean_sd(steady_speeds(r.steps))
        rows.append({"target": v, "mean": mean, "sd": sd, "error": None if mean is None else mean - v,
                     "steps": len(r.steps), "fell": r.fell, "fall_reason": r.fall_reason or None,
                     "swing_rms_m": r.swing_rms_m, "wall_s": round(r.wall_s, 3), "sim_s": round(r.sim_s, 3)})
    if not args.json:
        print(f"{'target':>7s} {'mean':>8s} {'sd':>8s} {'error':>8s} {'steps':>5s} {'swing RMS':>9s}")
        for r in rows:
            print(f"{r['target']:7.3f} {_num(r['mean']):>8s} {_num(r['sd']):>8s} {_num(r['error']):>8s} "
                  f"{r['steps']:5d} {_num(r['swing_rms_m']):>9s}"
                  + (f"  FELL {r['fall_reason']}" if r["fell"] else ""))
    return {"robot": "sim", "mode": "batch", "duration_s": args.duration, "results": rows}


def _graph(args) -> int:
    from trials.graph import run_composed, run_separate

    files = args.params_files or [params_file(n) for n in DEFAULT_PARAMS]
    for f in files:
        if not f.is_file():
            print(f"walker graph: params file {f} not found", file=sys.stderr)
            return 2
    if not args.composed:
        return run_separate(files, args.ros_args)
    return run_composed(files, args.ros_args, intra_process=args.intra_process)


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
    return "-" if x is None or x != x else f"{x:.4f}"  # None or NaN: not measured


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
    if args.command == "record":
        return _record(args)
    if args.command == "can":
        from hardware_bridge.cli import run as run_can

        return run_can(args)
    if args.command in ("stop", "start"):
        return _gait_request(args)
    t0 = time.perf_counter()
    try:
        if args.command == "reproduce":
            report = _energy(args) if args.experiment == "energy" else _tracking(args)
        elif args.command == "trial":
            report = _trial(args)
        elif args.command == "report":
            report = _report(args)
        else:
            report = _sweep(args)
    except ParamError as err:
        print(f"walker: parameter error: {err}", file=sys.stderr)
        return 2
    except RuntimeError as err:
        print(f"walker {args.command}: {err}", file=sys.stderr)
        return 1
    if getattr(args, "out", None) and args.command in ("trial", "sweep"):
        args.out.mkdir(parents=True, exist_ok=True)
        path = args.out / f"{args.command}.json"
        path.write_text(json.dumps(report, indent=1) + "\n")
        _log(f"wrote {path}")
    _log(f"done in {time.perf_counter() - t0:.1f} s")
    if args.json:
        report["wall_s"] = round(time.perf_counter() - t0, 3)
        json.dump(report, sys.stdout, indent=1)
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
