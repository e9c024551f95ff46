"""The paper's numerical results in our two-mass simulator (seed 1 §4.1, Table IV)."""

import json

import numpy as np
import pytest

from gait.params import GaitParams, NumericalSimParams, RobotParams
from gait.reproduce import energy_experiment
from gait.twomass import TwoMassSim
from trials.cli import main
from walker_config import load_yaml


@pytest.fixture(scope="module")
def table_iv(repo_root):
    p = repo_root / "params"
    return (load_yaml(RobotParams, p / "numerical_robot.yaml"),
            load_yaml(GaitParams, p / "numerical_gait.yaml"),
            load_yaml(NumericalSimParams, p / "numerical_sim.yaml"))


@pytest.fixture(scope="module")
def energy_report(table_iv):
    report, _ = energy_experiment(*table_iv, speed=0.2, methods=["condition_1", "condition_2", "bezier"],
                                  duration_s=5.0)
    return report["methods"]


@pytest.mark.slow  # three 5 s two-mass runs (26 s)
def test_condition_2_spring_leg_variation_matches_the_paper(energy_report):
    """Fig. 5: 0.0466 J (I) and 0.0380 J (II) in the paper; issue bound: < 0.06 J and < 0.03 J."""
    c2 = energy_report["condition_2"]
    assert not c2["fell"] and c2["I"]["supports"] >= 2
    assert c2["I"]["max_min_J"] < 0.06
    assert c2["II"]["max_min_J"] < 0.03


@pytest.mark.slow  # three 5 s two-mass runs (26 s)
def test_proposed_methods_stay_far_below_the_comparison(energy_report):
    comparison = energy_report["bezier"]
    for method in ("condition_1", "condition_2"):
        for phase in ("I", "II"):
            ours = energy_report[method][phase]["max_min_J"]
            theirs = comparison[phase]["max_min_J"]
            assert theirs >= 0.3
            assert ours * 10 < theirs, (method, phase, ours, theirs)  # an order of magnitude


@pytest.mark.slow  # long two-mass runs (3-8 s)
def test_walks_and_tracks_without_falling(table_iv):
    targets = [0.2, 0.3, 0.4]
    results = TwoMassSim(*table_iv, targets, "condition_2").run(6.0)
    for r in results:
        v = r.steady_speeds()
        assert not r.fell and len(r.steps) >= 4
        assert abs(v.mean() - r.target_speed) < 0.01  # no offset calibration needed
        assert v.std() < 0.005


@pytest.mark.slow  # long two-mass runs (3-8 s)
def test_speed_follows_the_target_monotonically(table_iv):
    results = TwoMassSim(*table_iv, [0.1, 0.15, 0.25, 0.35, 0.5], "condition_2").run(5.0)
    means = [r.steady_speeds().mean() for r in results]
    assert not any(r.fell for r in results)
    assert np.all(np.diff(means) > 0.04)


@pytest.mark.slow  # long two-mass runs (3-8 s)
def test_deterministic(table_iv):
    a = TwoMassSim(*table_iv, [0.3], "condition_2").run(1.5)[0]
    b = TwoMassSim(*table_iv, [0.3], "condition_2").run(1.5)[0]
    assert [s.midstance_speed for s in a.steps] == [s.midstance_speed for s in b.steps]
    assert a.steps


def test_unknown_method_is_refused(table_iv):
    with pytest.raises(ValueError, match="unknown trajectory method 'spline'"):
        TwoMassSim(*table_iv, [0.3], "spline")


@pytest.mark.slow  # long two-mass runs (3-8 s)
def test_cli_energy_json_contract(capsys):
    assert main(["reproduce", "energy", "--json", "--methods", "condition_2", "--duration", "3"]) == 0
    out = capsys.readouterr()
    report = json.loads(out.out)  # stdout holds only the JSON
    assert report["target_speed"] == 0.2
    phases = report["methods"]["condition_2"]
    assert set(phases) >= {"I", "II", "III"} and {"max_min_J", "end_begin_J"} <= set(phases["I"])
    assert "[walker]" in out.err


@pytest.mark.slow  # long two-mass runs (3-8 s)
def test_cli_tracking_json_contract(capsys, tmp_path):
    argv = ["reproduce", "tracking", "--json", "--methods", "condition_2", "--targets", "0.25,0.35",
            "--duration", "4", "--offset", "none", "--plots", str(tmp_path)]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    rows = report["results"]
    assert [(r["method"], r["target"]) for r in rows] == [("condition_2", 0.25), ("condition_2", 0.35)]
    assert all({"mean", "sd", "steps", "fell"} <= set(r) for r in rows)
    assert (tmp_path / "tracking_fig6.png").stat().st_size > 1000


def test_cli_names_a_bad_parameter(tmp_path, capsys):
    bad = tmp_path / "gait.yaml"
    bad.write_text("kp: -1\n")
    assert main(["reproduce", "energy", "--gait-params", str(bad), "--duration", "1"]) == 2
    assert "gait.yaml: kp: must be >= 0.0" in capsys.readouterr().err


def test_cli_rejects_bad_targets():
    with pytest.raises(SystemExit) as exc:
        main(["reproduce", "tracking", "--targets", "0.5:0.1:0.1"])
    assert exc.value.code == 2


@pytest.mark.parametrize("argv", [["reproduce", "energy", "--duration", "-1"],
                                  ["reproduce", "tracking", "--duration", "0"],
                                  ["reproduce", "energy", "--speed", "fast"]])
def test_cli_rejects_non_positive_numbers(argv, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2 and "must be a number > 0" in capsys.readouterr().err
