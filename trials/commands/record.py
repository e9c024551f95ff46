"""``walker record``: the walker topics into a rosbag2 bag (trials.recorder) until Ctrl-C."""

from __future__ import annotations

import os
from pathlib import Path


def add_parser(sub) -> None:
    rec = sub.add_parser("record", help="record the walker topics into a rosbag2 bag (MCAP) until Ctrl-C")
    rec.add_argument("--out", type=Path, metavar="DIR", help="bag directory (default: bags/walker_<time>)")
    rec.add_argument("--topics", nargs="+", metavar="T", help="topics (default: every walker topic)")
    rec.epilog = "Everything after --ros-args goes to the recorder node, e.g. -p split_size_mb:=500"
    rec.set_defaults(run=run)


def run(args) -> int:
    from trials.recorder import main as recorder_main

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    ros = ["--ros-args"]
    if args.out:
        ros += ["-p", f"out:={args.out}"]
    if args.topics:
        ros += ["-p", f"topics:={','.join(args.topics)}"]
    return recorder_main(["walker-record", *ros, *args.ros_args])
