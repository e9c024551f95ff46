"""What the ``walker`` subcommands share: the log, the argparse types (:func:`float_in` and the bounded
floats of the parameter specs, :func:`float_spec`; the target lists), the params files and the walking
parameters they make, and the contract of the reporting subcommands (:func:`reporting`): with
``--json`` stdout holds only the JSON document, progress goes to stderr; exit status 0 on success, 2 on a
parameter error (the message names the file and key), 1 on a failure."""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

from walker_config import DEFAULT_PARAMS, ParamError, param_specs, params_file

#: the help of every --params-file (walker graph, trial, sweep)
PARAMS_FILES_HELP = ("ROS params file, repeatable (default: "
                     + ", ".join(f"params/{name}" for name in DEFAULT_PARAMS) + ")")


def log(msg: str) -> None:
    print(f"[walker] {msg}", file=sys.stderr, flush=True)


def num(x) -> str:
    return "-" if x is None or x != x else f"{x:.4f}"  # None or NaN: not measured




def targets(text: str) -> list[float]:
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


def add_json(p: argparse.ArgumentParser, help: str = "print only the JSON result on stdout") -> None:
    p.add_argument("--json", action="store_true", help=help)


def add_params_files(p: argparse.ArgumentParser) -> None:
    p.add_argument("--params-file", dest="params_files", type=Path, action="append", help=PARAMS_FILES_HELP)


def params_files(args=None) -> list[Path]:
    """``--params-file ...``, or (none given, or no ``args``) the default list
    (walker_config.DEFAULT_PARAMS)."""
    return (args.params_files if args is not None else None) or [params_file(n) for n in DEFAULT_PARAMS]


def walking_params(args=None):
    """(files, robot, gait, swing, contact) from ``--params-file`` (see :func:`params_files`; no ``args``:
    the shipped params); ParamError
    for a missing file or a bad key."""
    files = params_files(args)
    return (files, *load_walking_params(files))


def load_walking_params(files):
    """(robot, gait, swing, contact) from ``files`` in order (each file may hold any of the sections; later
    files win, as with repeated ``--params-file``); ParamError for a missing file or a bad key."""
    from gait.params import ContactParams, GaitParams, RobotParams, SwingParams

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
    return robot, gait, swing, contact


def _merge(current, path: Path):
    import dataclasses

    import yaml

    from walker_config import from_mapping, unwrap_ros_params

    data = unwrap_ros_params(yaml.safe_load(path.read_text()) or {})
    names = set(param_specs(type(current)))
    mine = {k: v for k, v in data.items() if k in names}
    if not mine:
        return current
    return from_mapping(type(current), {**dataclasses.asdict(current), **mine}, str(path))


def reporting(command: Callable[[argparse.Namespace], dict], saved_as: str | None = None
              ) -> Callable[[argparse.Namespace], int]:
    """The exit status of a reporting subcommand (reproduce, trial, report, sweep), whose ``command``
    returns the JSON document: 2 after a ParamError, 1 after a RuntimeError (both named on stderr), else 0;
    ``saved_as``: also written into ``--out DIR`` when that is given; with ``--json`` the document (with
    ``wall_s``) is all of stdout. A document with ``aborted`` set (a hardware trial's abort),
    ``recording_lost`` (the recorder died or stopped: the bag is short), ``report_error`` or ``save_error``
    (the report or ``saved_as`` could not be written: a full disk) exits 1 after it is written."""

    def run(args: argparse.Namespace) -> int:
        t0 = time.perf_counter()
        try:
            report = command(args)
        except ParamError as err:
            print(f"walker: parameter error: {err}", file=sys.stderr)
            return 2
        except RuntimeError as err:
            print(f"walker {args.command}: {err}", file=sys.stderr)
            return 1
        if saved_as and getattr(args, "out", None):
            path = args.out / saved_as
            try:
                args.out.mkdir(parents=True, exist_ok=True)
                path.write_text(json.dumps(report, indent=1) + "\n")
                log(f"wrote {path}")
            except OSError as err:  # e.g. the disk full: the document still goes to stdout, exit 1
                report["save_error"] = f"{path}: {err.strerror or err}"
                log(f"not written: {report['save_error']}")
        log(f"done in {time.perf_counter() - t0:.1f} s")
        if args.json:
            report["wall_s"] = round(time.perf_counter() - t0, 3)
            json.dump(report, sys.stdout, indent=1)
            sys.stdout.write("\n")
        if report.get("aborted"):
            print(f"walker {args.command}: aborted: {report['aborted']}", file=sys.stderr)
            return 1
        if report.get("recording_lost"):
            print(f"walker {args.command}: recording lost: {report['recording_lost']}", file=sys.stderr)
            return 1
        for key in ("report_error", "save_error"):  # the trial ran; what it should have written did not
            if report.get(key):
                print(f"walker {args.command}: {key.replace('_', ' ')}: {report[key]}", file=sys.stderr)
                return 1
        return 0

    return run
