"""Benchmark: the cost of one walker record on the wire, message objects against raw CDR.

For each record (msgs_py.records) it times, in µs per message:
- ``publish side``: ``encode`` + rclpy's ``serialize_message`` (what ``publish(msg)`` does) against
  ``to_cdr`` (what the nodes publish now);
- ``take side``: rclpy's ``deserialize_message`` + ``decode`` (a typed subscription) against ``from_cdr``
  (a raw subscription).
No ROS graph runs; it is a figure, not a pass/fail test.

    python bench/bench_msgs_codec.py [--number 20000] [--json]
"""

from __future__ import annotations

import argparse
import json
import timeit

from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray

from msgs_py.records import (
    EnergyStatus,
    WalkerPhase,
    WalkerPlan,
    WalkerState,
    decode,
    encode,
    from_cdr,
    to_cdr,
)

RECORDS = (WalkerState, WalkerPhase, WalkerPlan, EnergyStatus)


def _us(fn, number: int) -> float:
    return round(1e6 * min(timeit.repeat(fn, number=number, repeat=3)) / number, 2)


def measure(cls, number: int) -> dict:
    record = cls(stamp_sec=12, stamp_nanosec=345)
    raw = to_cdr(record)
    return {"record": cls.SCHEMA, "fields": len(encode(record).data), "bytes": len(raw),
            "publish_msg_us": _us(lambda: serialize_message(encode(record)), number),
            "publish_cdr_us": _us(lambda: to_cdr(record), number),
            "take_msg_us": _us(lambda: decode(cls, deserialize_message(raw, Float64MultiArray), "/t"),
                               number),
            "take_cdr_us": _us(lambda: from_cdr(cls, raw, "/t"), number)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--number", type=int, default=20000, help="calls per timing (best of 3)")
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
