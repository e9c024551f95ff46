"""The ``walker`` parser (trials.cli, trials.commands): float_in and the limits of the parameter specs,
the default params files, options before or after a subcommand, and the names taken from msgs_py.topics."""

import argparse
import ast
from pathlib import Path

import pytest

from gait.params import GaitParams, NumericalSimParams
from msgs_py import topics
from trials.cli import build_parser, main
from trials.commands import reproduce, trial
from trials.commands.common import PARAMS_FILES_HELP, params_files
from walker_config import DEFAULT_PARAMS, param_specs, params_file
from walker_config.argtypes import NONNEGATIVE, POSITIVE, float_in, float_spec


def parse(*argv):
    return build_parser().parse_args(list(argv))


@pytest.mark.parametrize(("check", "text", "message"), [
    (POSITIVE, "0", "must be a number > 0, got '0'"),
    (POSITIVE, "fast", "must be a number > 0, got 'fast'"),
    (NONNEGATIVE, "-0.1", "must be a number >= 0, got '-0.1'"),
    (float_in(0.0, 2.0, label="speed", unit="m/s"), "nan", "speed must be a number in [0, 2] m/s, got 'nan'"),
    (float_in(0.0, 10.0, lo_open=True), "0", "must be a number in (0, 10], got '0'"),
    (float_in(hi=1.5), "2", "must be a number <= 1.5, got '2'"),
])
def test_float_in_refuses_what_is_out_of_range_and_says_the_range(check, text, message):
    with pytest.raises(argparse.ArgumentTypeError) as err:
        check(text)
    assert str(err.value) == message


def test_float_in_admits_its_bounds_as_float_parses_them():
    assert NONNEGATIVE("0") == 0.0 and POSITIVE("1e-9") == 1e-9 and POSITIVE("inf") == float("inf")
    assert float_in(0.0, 2.0)("2") == 2.0
    with pytest.raises(ValueError):
        float_in()


def test_the_bounded_flags_take_their_limits_from_the_specs():
    speed = param_specs(GaitParams)["target_speed_mps"]
    assert (trial.SPEED.lo, trial.SPEED.hi, trial.SPEED.lo_open) == (speed["lo"], speed["hi"],
                                                                     speed["lo_open"])
    assert trial.SPEED.unit == speed["unit"]
    duration = param_specs(NumericalSimParams)["duration_s"]
    assert (reproduce.DURATION.lo, reproduce.DURATION.lo_open) == (duration["lo"], duration["lo_open"])
    stride = float_spec(GaitParams, "la_iv_m")
    assert (trial.STRIDE.lo, trial.STRIDE.lo_open) == (stride.lo, stride.lo_open)


def test_walker_trial_refuses_a_speed_the_gait_spec_refuses(capsys):
    with pytest.raises(SystemExit) as exc:
        parse("trial", "--speed", "2.01")
    assert exc.value.code == 2
    assert "argument --speed: speed must be a number in [0, 2] m/s, got '2.01'" in capsys.readouterr().err
    assert parse("trial", "--speed", "2").speed == 2.0
    assert parse("trial", "--speed-at", "3:0.5").speed_schedule == [(3.0, 0.5)]
    with pytest.raises(SystemExit):
        parse("trial", "--step-length", "1:0")
    assert "T must be >= 0 s and L > 0 m" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["graph", "trial", "sweep"])
def test_the_default_params_files_are_walker_configs(command):
    args = parse(command)
    assert params_files(args) == [params_file(n) for n in DEFAULT_PARAMS]
    assert all(f"params/{n}" in PARAMS_FILES_HELP for n in DEFAULT_PARAMS)
    assert params_files(parse(command, "--params-file", "a.yaml")) == [Path("a.yaml")]


@pytest.mark.parametrize("kind", ["stop", "start"])
def test_stop_and_start_call_the_energy_planner_of_the_topic_contract(kind):
    assert parse(kind).node == "/" + topics.ENERGY_PLANNER


def test_the_can_options_come_before_or_after_the_subcommand():
    before = vars(parse("can", "--emulate", "--json", "--period", "0.001", "status"))
    after = vars(parse("can", "status", "--emulate", "--json", "--period", "0.001"))
    mixed = vars(parse("can", "--emulate", "status", "--json", "--period", "0.001"))
    assert before == after == mixed
    assert before["json"] is True and before["emulate"] is True and before["period"] == 0.001
    defaults = vars(parse("can", "status"))
    assert (defaults["json"], defaults["emulate"], defaults["period"], defaults["config"]) == (
        False, False, 0.002, None)
    jog = parse("can", "jog", "left_leg", "--by", "0.01", "--json")
    assert (jog.joint, jog.by, jog.json) == ("left_leg", 0.01, True)
    assert parse("can", "--config", "a.yaml", "scan", "--config", "b.yaml").config == Path("b.yaml")


def test_a_missing_bag_is_a_parameter_error(tmp_path, capsys):
    assert main(["report", str(tmp_path / "no_bag"), "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and "walker: parameter error:" in out.err


def test_no_topic_name_is_spelled_out_in_trials():
    """Every topic name in trials/ comes from msgs_py.topics: no string constant there is one."""
    names = {v for k, v in vars(topics).items() if k.isupper() and isinstance(v, str) and v.startswith("/")}
    root = Path(trial.__file__).resolve().parents[1]
    found = []
    for path in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and node.value in names:
                found.append(f"{path.relative_to(root.parent)}:{node.lineno}: {node.value}")
    assert found == []


def test_with_json_what_writes_below_python_goes_to_stderr(tmp_path):
    """--json: stdout is the JSON document only, even when a C library (Fast DDS logs its errors to stdout)
    or a child process that inherits the descriptor writes to file descriptor 1."""
    import json
    import subprocess
    import sys

    code = ("import json, os, subprocess, sys\n"
            "from trials.cli import json_stdout\n"
            "with json_stdout(True):\n"
            "    os.write(1, b'[RTPS_TRANSPORT_SHM Error] from C\\n')\n"
            "    subprocess.run([sys.executable, '-c', 'print(\"from a child\")'], check=True)\n"
            "    json.dump({'ok': 1}, sys.stdout)\n"
            "print('after')\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == '{"ok": 1}after\n'  # the document, then the restored stdout
    assert json.loads(proc.stdout.removesuffix("after\n")) == {"ok": 1}
    assert "from C" in proc.stderr and "from a child" in proc.stderr


def test_walker_sweep_json_gives_its_skip_and_refuses_a_negative_one(capsys):
    """``walker sweep --json`` (docs/commands.md): stdout holds only the document, with ``skip``; the mean
    is of the steps from ``--skip`` on."""
    import json

    assert main(["sweep", "--targets", "0.3", "--duration", "5", "--workers", "1", "--skip", "4",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    (row,) = doc["results"]
    assert doc["skip"] == 4 and doc["mode"] == "batch" and row["target"] == 0.3 and not row["fell"]
    assert abs(row["mean"] - 0.3) < 0.05 and row["steps"] >= 6
    assert main(["sweep", "--targets", "0.3", "--skip", "-1", "--json"]) == 2
    assert "--skip -1" in capsys.readouterr().err


def test_a_document_that_cannot_be_saved_still_goes_to_stdout_and_the_exit_status_says_so(tmp_path, capsys):
    """A full disk (here: --out names a file, so the directory cannot be made): the JSON document is still
    all of stdout, with ``save_error`` naming the path, and the exit status is 1."""
    import argparse
    import json

    from trials.commands.common import reporting

    blocker = tmp_path / "not_a_dir"
    blocker.write_text("")
    run = reporting(lambda args: {"steps": [1, 2]}, saved_as="trial.json")
    status = run(argparse.Namespace(command="trial", out=blocker, json=True))
    doc = json.loads(capsys.readouterr().out)
    assert status == 1 and doc["steps"] == [1, 2]
    assert doc["save_error"].startswith(str(blocker / "trial.json"))
