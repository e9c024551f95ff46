"""``walker can ...``: the CAN bring-up tools of hardware_bridge.cli. The options of ``walker can``
(``--config``, ``--interface``, ``--emulate``, ``--period``, ``--json``) come before or after the
subcommand: ``walker can --json status`` and ``walker can status --json`` are the same."""

from __future__ import annotations


def add_parser(sub) -> None:
    from hardware_bridge.cli import add_parser as add_can_parser

    add_can_parser(sub)
    sub.choices["can"].set_defaults(run=run)


def run(args) -> int:
    from hardware_bridge.cli import run as run_can

    return run_can(args)
