"""``walker trial``: a walking trial -- the MuJoCo robot through the node graph (trials.trial), or with
``--batch`` the same controller code without ROS (trials.batch) -- its bag, report and summary."""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import time
from pathlib import Path

from gait.params import GaitParams
from gait.steps import mean_sd, steady_speeds
from trials.commands.common import add_json, add_params_files, log, num, reporting, walking_params
from walker_config import ParamError, params_file
from walker_config.argtypes import NONNEGATIVE, POSITIVE, float_spec

SPEED = float_spec(GaitParams, "target_speed_mps", label="speed", unit=True)  # in [0, 2] m/s
STRIDE = float_spec(GaitParams, "la_iv_m")  # the stride: > 0


def add_walking_options(p: argparse.ArgumentParser) -> None:
    """--duration, --params-file, --json: what ``walker trial`` and ``walker sweep`` share."""
    p.add_argument("--duration", type=POSITIVE, default=20.0, help="simulated seconds (default: 20)")
    add_params_files(p)
    add_json(p)


def _push(text: str):
    from trials.batch import parse_push

    try:
        return parse_push(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _step_length(text: str) -> tuple[float, float]:
    parts = text.split(":")
    try:
        t, length = (float(x) for x in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--step-length takes T:L (s, m), got {text!r}") from None
    if not (NONNEGATIVE.admits(t) and STRIDE.admits(length)):
        raise argparse.ArgumentTypeError(f"--step-length {text}: T must be {NONNEGATIVE.limits} s and L "
                                         f"{STRIDE.limits} m")
    return t, length


def _speed_at(text: str) -> tuple[float, float]:
    try:
        t, v = text.split(":")
        return float(t), SPEED(v)
    except (ValueError, argparse.ArgumentTypeError):
        raise argparse.ArgumentTypeError(f"--speed-at takes T:V (s, m/s), got {text!r}") from None


def add_parser(sub) -> None:
    tri = sub.add_parser("trial", help="a walking trial: the MuJoCo robot through the node graph (or "
                         "--batch: the same controller code without ROS)")
    tri.add_argument("--robot", choices=("sim", "can", "can-emulated"), default="sim",
                     help="sim: the MuJoCo sim bridge; can: the robot, through the CAN hardware bridge "
                          "(preflight, arm with the ramp, walk, the FPE stop at the end, disarm; a fall, a "
                          "fault, an e-stop or Ctrl-C aborts: damping, then disabled; README \"First walk "
                          "on the robot\"); can-emulated: exactly that, on virtual buses against the motor "
                          "emulator driving the MuJoCo robot (the rehearsal) (default: sim)")
    tri.add_argument("--can-config", type=Path, metavar="YAML",
                     help="--robot can / can-emulated: the CAN configuration (default: the package's "
                          "params/can.yaml)")
    tri.add_argument("--emulate-fault", dest="emulate_faults", action="append", default=[],
                     metavar="KIND[:TARGET][=VALUE][@T]",
                     help="--robot can-emulated: a fault of the emulated robot at its time T s (default 0: "
                          "before the preflight), to rehearse a refusal or an abort; kinds: silent:JOINT, "
                          "error:JOINT=CODE, hot:JOINT=DEGC, offset:JOINT=D, bus-off:BUS=S, sensors-silent; "
                          "repeatable")
    tri.add_argument("--speed", type=SPEED, default=0.3, help="target speed, m/s (default: 0.3)")
    add_walking_options(tri)
    tri.add_argument("--push", dest="pushes", type=_push, action="append", default=[],
                     metavar="T:F[:D]|@STEP:F[:D]",
                     help="push the torso with F N (+ forward) at sim time T s, or at the midstance of step "
                          "STEP, for D s (default 0.15); repeatable")
    tri.add_argument("--speed-at", dest="speed_schedule", type=_speed_at, action="append", default=[],
                     metavar="T:V", help="publish /cmd_vel V m/s at sim time T s; repeatable")
    tri.add_argument("--step-length", dest="stride_schedule", type=_step_length, action="append", default=[],
                     metavar="T:L", help="from sim time T s, steps of stride L m (seed 2's step-to-step "
                                         "command, /walker/step_length); repeatable")
    tri.add_argument("--floor-friction", type=POSITIVE, metavar="MU",
                     help="sliding friction of the sim floor (default: the model's 1.0), also the contact "
                          "monitor's friction_mu (the sim bridge's floor_friction, the phase detector's "
                          "friction_mu)")
    tri.add_argument("--start", choices=("push", "standing"), default="push",
                     help="push: from the ready pose with the start push (the default); standing: from the "
                          "standing pose, the energy planner's ~/start at sim time 0.5 s (the rear leg "
                          "turns the hip forward, then the robot falls into the gait)")
    tri.add_argument("--stop-at", type=NONNEGATIVE, metavar="T",
                     help="call the energy planner's ~/stop at sim time T s: the last step's stride from "
                          "foot-placement estimation (seed 2 B.10), then standing; the summary adds "
                          "stopped, final_speed and stop")
    tri.add_argument("--terrain", default="flat", metavar="flat|stairs:H:N",
                     help="the ground: flat, or stairs:H:N -- N steps of H m up (the first riser at 1.2 m, "
                          "treads 0.6 m), a landing, N steps down; the sim's scene and the energy planner's "
                          "terrain hint (seed 2 §4) (default: flat)")
    tri.add_argument("--boom", choices=("slides", "radial"), default="slides",
                     help="the simulated boom: slides (two massless slides, the planar model's) or radial (a "
                          "1.8 m lab boom's arm: yaw and elevation hinges, the arm's mass and counterweight, "
                          "bending, pivot friction, a parallelogram -- the robot walks on a circle; the "
                          "sensors stay planar, x the arc length); --robot sim, or can-emulated's plant "
                          "(its geometry can.yaml's sensors.boom); a flat floor (default: slides)")
    tri.add_argument("--composed", action="store_true", help="the five nodes in one process")
    tri.add_argument("--realtime", action="store_true", help="wall-paced sim instead of lockstep")
    tri.add_argument("--control-period", type=POSITIVE, metavar="S",
                     help="the bridge's control period, s: one sample and one command per period, a "
                          "multiple of the sim's 0.5 ms physics step (default: 0.001; --robot can: the "
                          "hardware bridge's 0.002)")
    tri.add_argument("--bridge-wrap", type=shlex.split, default=[], metavar="CMD",
                     help="start the bridge under this command, e.g. 'ip netns exec robot env "
                          "ROS_STATIC_PEERS=10.0.0.2' (the bridge on another host's network, README "
                          "\"Robot and workstation\") or 'taskset -c 1'; the bridge then runs in a "
                          "process of its own, with --composed too (the five controllers composed)")
    tri.add_argument("--batch", action="store_true", help="no ROS: gait.controller against the simulator")
    tri.add_argument("--no-record", dest="record", action="store_false",
                     help="no bag and no report (through the graph a trial records both by default)")
    tri.add_argument("--video", action="store_true",
                     help="after the trial, render its bag into report/video.mp4 (30 fps, a side camera "
                          "following the torso) and report/poster.png, offscreen; through the graph, "
                          "recorded")
    tri.add_argument("--out", type=Path, metavar="DIR",
                     help="trial directory: trial.json, bag/ and report/ (default: out/trials/<date>_<time>)")
    tri.set_defaults(run=reporting(_trial, saved_as="trial.json"))


def _check(args) -> None:
    """The combinations refused before anything runs (ParamError)."""
    if args.batch and args.robot != "sim":
        raise ParamError(f"--batch runs the ROS-free simulator: it has no --robot {args.robot}")
    if args.robot == "can":
        for given, flag in ((args.pushes, "--push"), (args.floor_friction is not None, "--floor-friction"),
                            (args.video, "--video")):
            if given:
                raise ParamError(f"{flag}: not on the robot (--robot can): the push, the floor and the "
                                 "video are the simulator's; rehearse with --robot can-emulated")
        if args.terrain != "flat":
            raise ParamError(f"--terrain {args.terrain}: not on the robot (--robot can): the ground is "
                             "what it walks on; the terrain hint is for the simulated stairs")
    if args.boom != "slides" and args.robot == "can":
        raise ParamError(f"--boom {args.boom}: the simulated boom (--robot sim, or the emulated robot's "
                         "plant: --robot can-emulated); the robot's is the one it is on, its geometry in "
                         "can.yaml's sensors.boom")
    if args.boom == "radial" and args.terrain != "flat":
        raise ParamError(f"--terrain {args.terrain}: not on the radial boom: the stairs' treads are straight "
                         "boxes and the radial robot walks on a circle (use --boom slides)")
    if args.emulate_faults and args.robot != "can-emulated":
        raise ParamError("--emulate-fault: only for the emulated robot (--robot can-emulated)")
    if args.can_config is not None and args.robot == "sim":
        raise ParamError("--can-config: for --robot can or can-emulated (the sim has no CAN bus)")
    if args.start == "standing" and args.robot != "sim":
        raise ParamError(f"--start standing: the {args.robot} robot starts hanging in its harness; only the "
                         f"sim starts from the standing pose")
    if args.terrain != "flat" and args.robot != "sim":
        raise ParamError(f"--terrain {args.terrain}: the {args.robot} robot's emulated plant has a flat "
                         f"floor")
    if args.video and (args.batch or not args.record):
        raise ParamError("--video renders the trial's bag: it needs a recorded trial through the graph "
                         f"(not {'--batch' if args.batch else '--no-record'})")
    if args.batch and (args.bridge_wrap or args.control_period is not None):
        raise ParamError("--batch runs no bridge: --bridge-wrap and --control-period are the graph's")
    if args.stop_at is not None and args.stop_at >= args.duration:
        raise ParamError(f"--stop-at {args.stop_at}: not before the end of the trial (--duration "
                         f"{args.duration})")


def _trial(args) -> dict:
    files, robot, gait, swing, contact = walking_params(args)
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
        log(f"step {step.index:3d}  t {step.t:7.3f} s  midstance {step.midstance_speed:6.3f} m/s  "
            f"length {step.step_length:6.3f} m  period {step.period:5.3f} s")

    _check(args)
    if args.batch:
        from trials.batch import run_trial

        result = run_trial(robot, gait, swing, duration_s=args.duration, pushes=args.pushes,
                           speed_schedule=args.speed_schedule, stride_schedule=args.stride_schedule,
                           on_step=progress, contact=contact,
                           floor_friction=args.floor_friction, start=args.start, stop_at_s=args.stop_at,
                           boom=args.boom)
        mode = "batch"
    else:
        from trials.trial import HARDWARE, GraphTrialConfig, run_graph_trial

        realtime = args.realtime or args.robot == "can"  # the robot does not wait
        if args.robot in HARDWARE and args.stop_at is None:  # a hardware trial ends with the FPE stop
            args.stop_at = args.duration
        mode = ("composed" if args.composed else "separate") + (" realtime" if realtime else " lockstep")
        info = {"robot": args.robot, "target_speed": args.speed, "duration_s": args.duration, "mode": mode,
                "control_period_s": args.control_period,
                "floor_friction": args.floor_friction, "start": args.start, "stop_at": args.stop_at,
                "terrain": args.terrain, "boom": args.boom,
                "speed_schedule": [list(x) for x in args.speed_schedule],
                "step_length_schedule": [list(x) for x in args.stride_schedule],
                "pushes": [p.as_dict() for p in args.pushes],
                "params": {"robot": dataclasses.asdict(robot), "gait": dataclasses.asdict(gait),
                           "swing": dataclasses.asdict(swing)}}
        bag = args.out / "bag" if args.record else None
        cfg = GraphTrialConfig(args.speed, args.duration, args.pushes, args.speed_schedule, args.composed,
                               realtime, files, params_file("sim.yaml"), record=bag, info=info,
                               robot=args.robot, floor_friction=args.floor_friction,
                               stride_schedule=args.stride_schedule, start=args.start,
                               stop_at_s=args.stop_at, terrain=args.terrain, boom=args.boom,
                               can_config=args.can_config,
                               emulate_faults=",".join(args.emulate_faults),
                               control_period_s=args.control_period, bridge_wrap=args.bridge_wrap)
        if args.emulate_faults:
            from hardware_bridge.config import load_can_config
            from hardware_bridge.emulator import parse_faults

            try:  # a malformed fault is a parameter error before anything runs
                parse_faults(cfg.emulate_faults, load_can_config(args.can_config))
            except ValueError as err:
                raise ParamError(f"--emulate-fault: {err}") from None
        result = run_graph_trial(cfg, log, progress)
    report = result.as_dict()
    if not args.batch and args.record:
        from trials.report import report as write_report

        log(f"bag: {bag}")
        if args.video:
            log("rendering the video (offscreen, after the trial)")
        report["bag"] = str(bag)
        try:
            summary, written = write_report(bag, args.out / "report", video=args.video)
        except OSError as err:  # e.g. the disk full: the trial's figures still go out, and it exits 1
            report.update(report=None, report_error=f"{args.out / 'report'}: {err.strerror or err}")
            log(f"report not written: {report['report_error']}")
        else:
            report["report"] = str(args.out / "report")
            if args.video:
                report["video"] = summary["video"]
                if "error" in summary["video"]:
                    log(f"video not made: {summary['video']['error']}")
            log(f"report: {args.out / 'report'} ({len(written)} files)")
    mean, sd = mean_sd(steady_speeds(result.steps))
    walk_s = result.walk_wall_s
    report.update(robot=args.robot, mode=mode, steady_mean_speed=mean, steady_sd_speed=sd,
                  real_time_factor=round(result.sim_s / result.wall_s, 3) if result.wall_s else None,
                  walk_real_time_factor=round(result.sim_s / walk_s, 3) if walk_s > 0 else None)
    if not args.json:
        print(f"{mode} trial at {args.speed} m/s{' on the radial boom' if args.boom == 'radial' else ''}: "
              f"{len(result.steps)} steps in {result.sim_s:.2f} s sim, "
              f"{result.wall_s:.1f} s wall (RTF {report['real_time_factor']}, walking "
              f"{report['walk_real_time_factor']}); steady midstance speed "
              f"{num(mean)} ± {num(sd)} m/s; swing CoM RMS {num(result.swing_rms_m)} m"
              + (f"; FELL: {result.fall_reason}" if result.fell else "")
              + (f"; ABORTED: {result.abort}" if result.abort else "")
              + (f"; stopped {result.stopped}, final speed {num(result.final_speed)} m/s"
                 if args.stop_at is not None else "")
              + (f"; {len(report.get('contact_events') or [])} contact event(s)"
                 if report.get("contact_events") else ""))
    return report
