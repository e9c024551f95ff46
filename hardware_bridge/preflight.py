"""The checks before a hardware trial arms (``walker trial --robot can``; the bridge's ``~/preflight``).

ROS-free: :func:`preflight` reads the buses' link state and what the bridge's last cycles heard
(hardware_bridge.core.BridgeCore), and returns one line per problem, each naming the bus or joint and the
value against its limit::

    can1: the link is down (ip link set can1 up type can bitrate 1000000)
    right_hip: 71 degC, at or above preflight.temperature_max_c 60 degC

A trial is refused while any line is returned. What is checked:

- every bus: a SocketCAN link is up, at the configured bit rate, not bus-off or error-passive (from
  ``ip -details -json link show``); a virtual bus (the emulator) has no link to check; no bus-off was seen;
- every motor and the sensor board answer (their replies no older than ``safety.stale_reply_periods``), and
  no motor's replies contradict its configuration (BridgeCore.contradictions: another firmware's reply
  length, ...);
- no motor reports an error code, and every known temperature is below ``preflight.temperature_max_c``
  (an ODrive on firmware 0.5 reports none: said, not refused);
- every joint's position is within its limits and, for the joints ``preflight.harness`` names, within its
  tolerance of the harness pose: the robot hangs in its harness, ready to be armed.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from collections.abc import Callable
from dataclasses import dataclass, field

from .core import BridgeCore

__all__ = ["Link", "PreflightResult", "link_state", "preflight"]

#: SocketCAN controller states (linux/can/netlink.h, as ip prints them) in which the trial is refused
BAD_CAN_STATES = ("ERROR-PASSIVE", "BUS-OFF", "STOPPED", "SLEEPING")


@dataclass(frozen=True)
class Link:
    """A SocketCAN interface as ``ip`` reports it."""

    up: bool
    bitrate: int | None  # None: not reported (a vcan, or the driver gives no bit timing)
    state: str = ""  # the CAN controller state, e.g. ERROR-ACTIVE


@dataclass(frozen=True)
class PreflightResult:
    problems: tuple[str, ...]
    notes: tuple[str, ...] = ()  # what was not checked, and why
    checked: dict = field(default_factory=dict)  # per joint and bus: what was read

    @property
    def ok(self) -> bool:
        return not self.problems

    def message(self) -> str:
        if self.problems:
            return "preflight refused: " + "; ".join(self.problems)
        return "preflight passed" + (f" ({'; '.join(self.notes)})" if self.notes else "")


def parse_link(ip_json: str) -> Link:
    """:class:`Link` from ``ip -details -json link show dev CH``'s output."""
    (info,) = json.loads(ip_json)
    data = info.get("linkinfo", {}).get("info_data", {})
    bitrate = data.get("bittiming", {}).get("bitrate")
    return Link("UP" in info.get("flags", ()), None if bitrate is None else int(bitrate),
                data.get("state", ""))


def link_state(channel: str) -> Link | str:
    """The link of SocketCAN interface ``channel``, or why it could not be read."""
    ip = shutil.which("ip")
    if ip is None:
        return "`ip` (iproute2) is not installed: cannot read the link state"
    run = subprocess.run([ip, "-details", "-json", "link", "show", "dev", channel], capture_output=True,
                         text=True, timeout=5.0, check=False)
    if run.returncode != 0:
        return f"no such interface ({run.stderr.strip() or 'ip link show failed'})"
    try:
        return parse_link(run.stdout)
    except (ValueError, KeyError, TypeError) as err:
        return f"cannot read `ip link show {channel}`: {err}"


def preflight(core: BridgeCore, link: Callable[[str], Link | str] = link_state) -> PreflightResult:
    """What refuses a hardware trial now (the module docstring), from the last cycles' readings."""
    cfg = core.config
    problems: list[str] = []
    notes: list[str] = []
    checked: dict = {"buses": {}, "joints": {}}
    for name, bus in cfg.buses.items():
        if bus.interface != "socketcan":
            checked["buses"][name] = f"{bus.interface}: no link to check"
            continue
        state = link(bus.channel)
        if isinstance(state, str):
            problems.append(f"{name} ({bus.channel}): {state}")
            continue
        checked["buses"][name] = {"up": state.up, "bitrate": state.bitrate, "state": state.state}
        setup = f"ip link set {bus.channel} up type can bitrate {bus.bitrate} restart-ms 100"
        if not state.up:
            problems.append(f"{name} ({bus.channel}): the link is down ({setup})")
        elif state.bitrate is not None and state.bitrate != bus.bitrate:
            problems.append(f"{name} ({bus.channel}): bit rate {state.bitrate}, the configuration says "
                            f"{bus.bitrate} ({setup})")
        elif state.state in BAD_CAN_STATES:
            problems.append(f"{name} ({bus.channel}): controller {state.state}")
    problems.extend(core.problems())  # a silent sensor board, a bus-off seen
    problems.extend(core.contradictions())  # replies the configured firmware never sends (core.py)
    if core.board is not None and core.sensor_age >= cfg.safety.stale_reply_periods:
        msg = f"sensor board on {cfg.sensors.bus}: no answer"
        if not any(p.startswith(f"sensor board on {cfg.sensors.bus}") for p in problems):
            problems.append(msg)
    pf, stale = cfg.preflight, cfg.safety.stale_reply_periods
    for name, j in cfg.joints.items():
        r = core.readings[name]
        where = f"{name} (motor {j.motor_id} on {j.bus})"
        checked["joints"][name] = {"position": r.position, "temperature_c": r.temperature_c,
                                   "error_code": r.error_code, "age_periods": r.age_periods}
        if name in core.unreadable:  # it answers, with a value that is not a number: said by core.problems
            continue
        if r.age_periods >= stale:
            problems.append(f"{where}: no answer")
            continue
        if r.error_code:
            problems.append(f"{where}: reports error code {r.error_code:#x}")
        if r.temperature_c is None:
            notes.append(f"{name}: no temperature reported")
        elif r.temperature_c >= pf.temperature_max_c:
            problems.append(f"{where}: {r.temperature_c:.0f} degC, at or above preflight.temperature_max_c "
                            f"{pf.temperature_max_c:g} degC")
        if not j.position_min <= r.position <= j.position_max:
            problems.append(f"{where}: position {r.position:.4f} outside its limits [{j.position_min:g}, "
                            f"{j.position_max:g}]")
        elif name in pf.harness:
            h = pf.harness[name]
            if abs(r.position - h.position) > h.tolerance:
                problems.append(f"{where}: position {r.position:.4f}, not the harness pose {h.position:g} "
                                f"+- {h.tolerance:g}: hang the robot in its harness")
    return PreflightResult(tuple(problems), tuple(notes), checked)
