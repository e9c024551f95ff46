"""``walker report BAG``: plots and a summary of a trial from its bag (trials.report)."""

from __future__ import annotations

from pathlib import Path

from trials.commands.common import add_json, log, reporting
from walker_config import ParamError


def add_parser(sub) -> None:
    rep = sub.add_parser("report", help="plots and a summary of a trial from its bag")
    rep.add_argument("bag", type=Path, help="bag directory (or an .mcap file)")
    rep.add_argument("--out", type=Path, metavar="DIR", help="output directory (default: BAG_report)")
    add_json(rep, "print only the summary JSON on stdout")
    rep.set_defaults(run=reporting(_report))


def _report(args) -> dict:
    from trials.report import report as write_report

    try:
        summary, written = write_report(args.bag, args.out)
    except FileNotFoundError as err:
        raise ParamError(str(err)) from err
    for path in written:
        log(f"wrote {path}")
    if not args.json:
        print((written[-1]).read_text(), end="")
    return summary
