"""``walker report BAG``: plots and a summary of a trial from its bag (trials.report)."""

from __future__ import annotations

from pathlib import Path

from trials.commands.common import add_json, log, reporting
from walker_config import ParamError


def add_parser(sub) -> None:
    rep = sub.add_parser("report", help="plots and a summary of a trial from its bag")
    rep.add_argument("bag", type=Path, help="bag directory (or an .mcap file)")
    rep.add_argument("--out", type=Path, metavar="DIR", help="output directory (default: BAG_report)")
    rep.add_argument("--video", action="store_true",
                     help="also render the recorded joint states into video.mp4 (30 fps, a side camera "
                          "following the torso) and poster.png, offscreen (EGL with a GPU, else OSMesa)")
    add_json(rep, "print only the summary JSON on stdout")
    rep.set_defaults(run=reporting(_report))


def _report(args) -> dict:
    from trials.report import report as write_report

    try:
        summary, written = write_report(args.bag, args.out, video=args.video)
    except FileNotFoundError as err:
        raise ParamError(str(err)) from err
    if "error" in summary.get("video", {}):
        log(f"video not made: {summary['video']['error']}")
    for path in written:
        log(f"wrote {path}")
    if not args.json:
        print((written[-1]).read_text(), end="")
    return summary
