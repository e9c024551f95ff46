"""A command source gone wrong, for bench/fault_matrix.py's command faults: ``nodes.NAME`` as it is, except
that every command answering a sample stamped at or after AT_S (robot time) carries KIND in place of each
commanded value:

* ``nan``: NaN, which the topic contract reads as "not commanded" (the joints' commands stop);
* ``inf``: +inf, a command the bridge's decoder refuses (malformed);
* ``range``: 1000 (rad, m or N m) with the value's sign, far outside every joint's limits.

Only the serialization is replaced (msgs_py.joints.joint_command_cdr refuses to write a value that is not
finite, as a healthy node's must): the node's name, and so its place on the bridge's allowlist, and all it
computes are the real node's.

    python bench/faulty_source.py NAME KIND AT_S --ros-args ...
"""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from msgs_py.joints import JointCommand, joint_command_cdr, joint_state_cdr  # noqa: E402

KINDS = {"nan": lambda v: math.nan, "inf": lambda v: math.inf, "range": lambda v: math.copysign(1000.0, v)}


def corrupting(kind: str, at_ns: int):
    """``joint_command_cdr``, but from ``at_ns`` on with every commanded value replaced (module docstring)."""
    bad = KINDS[kind]

    def serialize(cmd: JointCommand) -> bytes:
        if cmd.stamp_ns < at_ns:
            return joint_command_cdr(cmd)
        names = tuple(dict.fromkeys([*cmd.position, *cmd.velocity, *cmd.effort]))
        columns = tuple([bad(values[n]) if n in values else math.nan for n in names] if values else []
                        for values in (cmd.position, cmd.velocity, cmd.effort))
        return joint_state_cdr(cmd.stamp_sec, cmd.stamp_nanosec, cmd.source, names, columns)

    return serialize


def main(argv: list[str]) -> int:
    if len(argv) < 3 or argv[1] not in KINDS:
        sys.exit(f"usage: python bench/faulty_source.py NAME {{{','.join(KINDS)}}} AT_S [--ros-args ...]")
    name, kind, at_s = argv[0], argv[1], float(argv[2])
    module = importlib.import_module(f"nodes.{name}")
    module.joint_command_cdr = corrupting(kind, round(at_s * 1e9))  # the node's own name for it
    return module.main([f"nodes.{name}", *argv[3:]])


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv[1:]))
    except KeyboardInterrupt:  # a Ctrl-C before the node's own handler is in (walker_ros.start)
        sys.exit(0)
