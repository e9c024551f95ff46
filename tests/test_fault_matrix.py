"""The process-fault matrix's CI subset (issue 20 item 2): bench/fault_matrix.py, one run each of a
controller SIGKILLed mid-walk on the emulated robot (then restarted, rejoined, re-armed), of a command source
sending +inf, and of a sim trial's recorder SIGKILLed. A 0.2 s hang, which the lockstep waits out, is in
tests/test_liveness.py; the sensor faults in tests/test_can_core.py and tests/test_hardware_trial.py. What
it checks is behaviour in the robot's periods, never the machine's speed."""


import pytest
from conftest import run_json

pytestmark = pytest.mark.slow


def _matrix(repo_root, tmp_path, fault: str, node: str, first_domain: int) -> dict:
    """One run; each test in a ROS domain of its own (a killed controller's endpoints outlive it)."""
    (row,) = run_json(repo_root, "bench/fault_matrix.py", "--runs", "1", "--faults", fault, "--nodes", node,
                      "--first-domain", str(first_domain), "--out", str(tmp_path), "--json",
                      timeout_s=900)["runs"]
    assert "error" not in row, row["error"]
    return row


def test_a_killed_command_source_is_damped_named_and_rejoins_and_the_robot_rearms(repo_root, tmp_path):
    row = _matrix(repo_root, tmp_path, "kill", "kick_controller", 28)
    assert row["damped_after_periods"] <= 2, row  # the watchdog's 2 periods (can.yaml)
    assert "watchdog" in row["reasons"][0] and row["named"], row
    # clamps happen in normal walking too (a leg's position moves at most velocity_max: the handover of a
    # leg between the two sources, docs/hardware.md); what must never happen is a motor holding a command
    # beyond its limits
    assert row["disabled_at_end"] and row["others_alive"] and not row["commands_beyond_limits_at_motors"], row
    # re-armed: arm accepted once the restarted controller is admitted (the fallen robot may fault again)
    why = {k: row.get(k) for k in ("rejoin_s", "rearm_message", "refused_after_restart", "silent_controllers",
                                   "command_publishers_at_rejoin", "intruders_at_rejoin")}
    assert row["rejoin_s"] is not None and row["rearm_message"].startswith("armed"), why


def test_a_command_source_sending_inf_is_refused_named_and_damped(repo_root, tmp_path):
    """The allowlisted swing generator itself sends +inf from the fault on (bench/faulty_source.py): every
    command of it is refused by name, the watchdog damps within its 2 periods naming the joint and the
    source, and no motor ever holds a command beyond its limits."""
    row = _matrix(repo_root, tmp_path, "inf-commands", "swing_generator", 26)
    assert row["damped_after_periods"] is not None and row["damped_after_periods"] <= 2, row
    assert "last from swing_generator" in row["reasons"][0] and row["named"], row
    assert row["commands_rejected"] > 0 and "from swing_generator: " in row["last_rejection"], row
    assert "is inf: not a finite number" in row["last_rejection"], row
    assert row["disabled_at_end"] and row["others_alive"] and not row["commands_beyond_limits_at_motors"], row


def test_a_killed_recorder_leaves_the_trial_walking_a_readable_bag_and_says_so(repo_root, tmp_path):
    row = _matrix(repo_root, tmp_path, "kill", "recorder", 27)
    assert row["walked_to_the_end"] and not row["fell"] and row["others_alive"], row
    assert row["named"] and row["recording_lost"] and row["exit"] == 1, row  # /diagnostics, JSON, status
    assert row["bag"]["readable"] and row["bag"]["steps"] >= 2, row  # up to the fault (its 3rd step)
