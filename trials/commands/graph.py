"""``walker graph``: the five controller nodes (trials.graph), as separate processes or ``--composed``."""

from __future__ import annotations

import sys

from trials.commands.common import add_params_files, params_files


def add_parser(sub) -> None:
    gr = sub.add_parser("graph", help="run the five controller nodes (separate processes, or --composed)")
    gr.add_argument("--composed", action="store_true", help="all nodes in one process, one executor")
    gr.add_argument("--no-intra-process", dest="intra_process", action="store_false",
                    help="with --composed: the nodes exchange the walker topics over DDS, as separate "
                         "processes do, instead of in-process (walker_ros/intra.py)")
    gr.add_argument("--lockstep", action="store_true",
                    help="beside a sim bridge in lockstep (its default mode): every node reads the control "
                         "streams reliably (-p lockstep:=true), so no period depends on a lost sample; "
                         "without it, best effort, for a wall-clock loop (the robot)")
    gr.add_argument("--with-sim-bridge", dest="sim_bridge", action="store_true",
                    help="with --composed: the sim bridge (sim_bridge/bridge_node.py) runs in the same "
                         "process, first on the bus: its samples and the controllers' commands never leave "
                         "the process, and in lockstep nothing waits on DDS (the fastest simulation "
                         "through the graph; its ROS args come after --ros-args with the others')")
    add_params_files(gr)
    gr.epilog = "Everything after --ros-args goes to every node, e.g. --ros-args -p use_sim_time:=true"
    gr.set_defaults(run=run)


def run(args) -> int:
    from trials.graph import run_composed, run_separate

    files = params_files(args)
    for f in files:
        if not f.is_file():
            print(f"walker graph: params file {f} not found", file=sys.stderr)
            return 2
    ros_args = [*args.ros_args, *(["-p", "lockstep:=true"] if args.lockstep else [])]
    if not args.composed:
        if args.sim_bridge:
            print("walker graph: --with-sim-bridge needs --composed", file=sys.stderr)
            return 2
        return run_separate(files, ros_args)
    if args.sim_bridge and not args.intra_process:
        print("walker graph: --with-sim-bridge needs the in-process bus (drop --no-intra-process)",
              file=sys.stderr)
        return 2
    return run_composed(files, ros_args, intra_process=args.intra_process, sim_bridge=args.sim_bridge)
