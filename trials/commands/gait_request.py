"""``walker stop`` / ``walker start``: one call of the energy planner's ``~/stop`` or ``~/start``
(std_srvs/Trigger). Exit 0 when it was accepted, 1 when refused (already standing / walking), 2 when
nobody answers."""

from __future__ import annotations

import json
import os
import sys

from msgs_py.topics import ENERGY_PLANNER
from walker_config.argtypes import POSITIVE

KINDS = {"stop": "stop walking: the step planned at the next touchdown is the last (its stride from "
                 "foot-placement estimation, seed 2 B.10), then the robot stands",
         "start": "start walking from standing (the rear leg turns the hip over the front foot, then the "
                  "robot falls into the gait)"}


def add_parser(sub) -> None:
    for kind, what in KINDS.items():
        g = sub.add_parser(kind, help=f"{what}: calls the energy planner's ~/{kind} (std_srvs/Trigger)",
                           description=f"{what[0].upper()}{what[1:]}. Calls the energy planner's ~/{kind} "
                                       "(std_srvs/Trigger); exit 0 accepted, 1 refused, 2 no answer.")
        g.add_argument("--node", default=f"/{ENERGY_PLANNER}", help="the energy planner's node name "
                       "(default: %(default)s)")
        g.add_argument("--timeout", type=POSITIVE, default=5.0, help="seconds to wait for the service "
                       "(default: 5)")
        g.add_argument("--json", action="store_true", help='print only {"service", "success", "message"}')
        g.set_defaults(run=run)


def run(args) -> int:
    """One call of ``<node>/<command>``; the exit status of the module docstring."""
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
                  f"{ENERGY_PLANNER} running, with this ROS_DOMAIN_ID?)", file=sys.stderr)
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
