"""`walker can ...` against the emulator (--emulate): the JSON contracts, the jog limits, the zero
confirmation and named configuration errors."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import yaml

pytestmark = pytest.mark.slow  # every test runs `walker can` in a process


def walker_can(repo_root, *args, stdin: str | None = None):
    proc = subprocess.run([sys.executable, "-m", "trials.cli", "can", *args], cwd=repo_root, input=stdin,
                          capture_output=True, text=True, timeout=120)
    return proc.returncode, proc.stdout, proc.stderr


def test_scan_finds_every_motor_and_the_board(repo_root):
    rc, out, err = walker_can(repo_root, "--emulate", "--json", "scan")
    assert rc == 0, err
    report = json.loads(out)  # stdout holds only the JSON
    assert set(report["motors"]) == {"left_hip", "left_leg", "right_hip", "right_leg"}
    assert all(m["answered"] for m in report["motors"].values())
    assert report["motors"]["left_leg"]["protocol"] == "odrive" and report["sensor_board"] is True


def test_status_reports_every_joint(repo_root):
    rc, out, err = walker_can(repo_root, "--emulate", "--json", "status")
    assert rc == 0, err
    report = json.loads(out)
    assert report["state"] == "inactive" and report["problems"] == []
    fields = {"position", "velocity", "effort", "temperature_c", "error_code"}
    assert fields <= set(report["joints"]["left_hip"])


def test_the_can_options_come_after_the_subcommand_too(repo_root):
    """``walker can status --emulate --json`` is ``walker can --emulate --json status``: same JSON."""
    rc, out, err = walker_can(repo_root, "status", "--emulate", "--json")
    assert rc == 0, err
    after = json.loads(out)  # stdout holds only the JSON
    rc, out, err = walker_can(repo_root, "--emulate", "--json", "status")
    assert rc == 0, err
    before = json.loads(out)
    assert set(after) == set(before) and set(after["joints"]) == set(before["joints"])
    assert (after["state"], after["problems"]) == (before["state"], before["problems"]) == ("inactive", [])


def test_jog_moves_one_joint_by_a_small_step_and_refuses_a_big_one(repo_root):
    rc, out, err = walker_can(repo_root, "--emulate", "--json", "jog", "left_leg", "--by", "0.01")
    assert rc == 0, err
    report = json.loads(out)
    assert report["end"] - report["start"] == pytest.approx(0.01, abs=1e-3)
    rc, out, err = walker_can(repo_root, "--emulate", "jog", "left_leg", "--by", "0.05")
    assert rc == 1 and "at most 0.0200" in err and out == ""


def test_zero_asks_first_and_sends_nothing_unconfirmed(repo_root):
    rc, out, err = walker_can(repo_root, "--emulate", "--json", "zero", "left_hip", stdin="no\n")
    assert rc == 1 and json.loads(out)["zeroed"] is False and "not confirmed" in err
    rc, out, err = walker_can(repo_root, "--emulate", "--json", "zero", "left_hip", stdin="left_hip\n")
    assert rc == 0 and json.loads(out)["zeroed"] is True


def test_bus_load_per_bus(repo_root):
    rc, out, err = walker_can(repo_root, "--json", "bus-load")
    assert rc == 0, err
    load = json.loads(out)["computed"]
    # a leg's bus: MIT command + reply and ODrive command + reply, 135 bits each, and an RTR request (55)
    assert load["can0"]["bits_per_cycle"] == 4 * 135 + 55
    assert load["can0"]["load"]["1000 Hz"] == pytest.approx(0.595)


def test_a_wrong_configuration_names_the_joint_and_key(repo_root, tmp_path):
    data = yaml.safe_load((repo_root / "params" / "can.yaml").read_text())
    data["joints"]["right_leg"]["motor_id"] = 99
    bad = tmp_path / "can.yaml"
    bad.write_text(yaml.safe_dump(data))
    rc, out, err = walker_can(repo_root, "--config", str(bad), "--emulate", "scan")
    assert rc == 2 and "joints.right_leg" in err and "motor_id" in err


def test_monitor_runs_for_a_while_and_reports_the_joints(repo_root):
    rc, out, err = walker_can(repo_root, "--emulate", "--json", "monitor", "--duration", "0.3")
    assert rc == 0, err
    assert set(json.loads(out)["joints"]) == {"left_hip", "left_leg", "right_hip", "right_leg"}


def test_enable_holds_then_disables(repo_root):
    rc, out, err = walker_can(repo_root, "--emulate", "--json", "enable", "--hold", "0.2")
    assert rc == 0, err
    report = json.loads(out)
    assert report["state_while_held"] in ("armed", "active") and "disarmed" in err


def test_disable_sends_every_motor_its_disable_frames(repo_root):
    rc, out, err = walker_can(repo_root, "--emulate", "--json", "disable")
    assert rc == 0, err
    report = json.loads(out)
    assert sorted(report["disabled"]) == ["left_hip", "left_leg", "right_hip", "right_leg"]
    assert report["failed"] == []
