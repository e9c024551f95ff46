"""Benchmark: the cost of one walker record on the wire, the labelled Float64MultiArray against the typed
walker_interfaces message, each as message objects and as raw CDR.

For each record (msgs_py.records) it times, in µs per message, the labelled arrays (msgs_py.labelled,
what the graph published before the typed messages) and the typed messages (msgs_py.typed, what it
publishes now):
- ``publish side``: ``encode`` + rclpy's ``serialize_message`` (what ``publish(msg)`` does) against
  ``labelled.to_cdr`` (raw CDR); typed: ``to_msg`` + ``serialize_message`` against ``typed.to_cdr``;
- ``take side``: rclpy's ``deserialize_message`` + ``decode`` (a subscription of message objects) against
  ``labelled.from_cdr`` (a raw subscription); typed: ``deserialize_message`` + ``from_msg`` against
  ``typed.from_cdr``.
The ``typed_vs_labelled`` ratios compare the raw CDR paths (what the per-sample chain runs) in the same
run: below 1, typed is cheaper. No ROS graph runs; it is a figure, not a pass/fail test.

    python bench/bench_msgs_codec.py [--number 20000] [--json]
"""

from __future__ import annotations

import argparse
import json
import timeit

from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray

from msgs_py import labelled, typed
from msgs_py.labelled import decode, encode
from msgs_py.typed import from_msg, message_class, to_msg

RECORDS = tuple(labelled.SCHEMA)  # the records that had a labelled form


def _best_us(calls: dict, number: int, repeat: int = 5) -> dict:
    """µs per call of each of ``calls`` (name -> function): the best of ``repeat`` rounds, the calls
    interleaved within each round, so labelled and typed see the same machine load."""
    best = dict.fromkeys(calls, float("inf"))
    for _ in range(repeat):
        for name, fn in calls.items():
            best[name] = min(best[name], timeit.timeit(fn, number=number) / number)
    return {name: round(1e6 * t, 2) for name, t in best.items()}


def measure(cls, number: int) -> dict:
    record = cls(stamp_sec=12, stamp_nanosec=345)
    raw = labelled.to_cdr(record)
    image, msg_cls = typed.to_cdr(record), message_class(cls)
    row = {"record": labelled.SCHEMA[cls], "fields": len(encode(record).data), "bytes": len(raw),
           "typed_bytes": len(image)}
    row.update(_best_us({
        "publish_msg_us": lambda: serialize_message(encode(record)),
        "publish_cdr_us": lambda: labelled.to_cdr(record),
        "take_msg_us": lambda: decode(cls, deserialize_message(raw, Float64MultiArray), "/t"),
        "take_cdr_us": lambda: labelled.from_cdr(cls, raw, "/t"),
        "publish_typed_msg_us": lambda: serialize_message(to_msg(record)),
        "publish_typed_cdr_us": lambda: typed.to_cdr(record),
        "take_typed_msg_us": lambda: from_msg(cls, deserialize_message(image, msg_cls), "/t"),
        "take_typed_cdr_us": lambda: typed.from_cdr(cls, image, "/t")}, number))
    row["typed_vs_labelled"] = {"publish": round(row["publish_typed_cdr_us"] / row["publish_cdr_us"], 2),
                                "take": round(row["take_typed_cdr_us"] / row["take_cdr_us"], 2)}
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=20000,
                    help="calls per timing (best of 5 interleaved rounds)")
    ap.add_argument("--json", action="store_true", help="print only the JSON")
    args = ap.parse_args()
    rows = [measure(cls, args.number) for cls in RECORDS]
    if args.json:
        print(json.dumps({"benchmark": "msgs_codec", "results": rows}))
        return
    for row in rows:
        print(" ".join(f"{k}={v}" for k, v in row.items()))


if __name__ == "__main__":
    main()
