"""The graph split across two machines (issue 20 item 5): bench/two_hosts.py makes "robot" and
"workstation" as two network namespaces of its own joined by a veth pair, DDS discovery on the link by
ROS_STATIC_PEERS beside LOCALHOST (README "Robot and workstation"). What it checks does not depend on the
machine's speed: the lockstep trial across the link equals the same code without ROS, the allowlist
refuses a rogue node of the workstation, and a cut link damps the joints within 2 periods of the last
command, after which the robot re-arms. (The realtime walk across the link, whose outcome depends on how
busy the machine is, is the bench's: bench/RESULTS.md.)"""

import subprocess
import sys
from pathlib import Path

import pytest
from conftest import run_json

pytestmark = pytest.mark.slow

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
from two_hosts import usable  # noqa: E402


@pytest.mark.skipif(bool(usable()), reason=f"two network namespaces: {usable()}")
def test_the_robot_walks_across_a_link_and_a_cut_link_or_a_rogue_node_damps_it(repo_root, tmp_path):
    doc = run_json(repo_root, "bench/two_hosts.py", "--checks", "lockstep", "rogue", "cut",
                   "--duration", "3", "--reference", "batch", "--out", str(tmp_path), "--json",
                   timeout_s=900)
    checks = doc["checks"]
    lockstep = checks["lockstep"]
    assert lockstep["equal"] and not lockstep["fell"] and lockstep["steps"] >= 3, lockstep
    rogue = checks["rogue"]
    assert rogue["named"] and "rogue" in rogue["intruders"] and rogue["refused"].get("rogue", 0) > 0, rogue
    assert rogue["damped"] and rogue["gone"] and rogue["rearmed"], rogue
    cut = checks["cut"]
    assert cut["damped_after_periods"] is not None and cut["damped_after_periods"] <= 2, cut
    assert "watchdog" in cut["reason"] and cut["commands_back"] and cut["rearmed"], cut
    assert doc["ok"]
    # the namespaces, and the veth pair with them, are gone with the run
    listed = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=True).stdout
    assert not any(ns in listed.split() for ns in doc["link"]["namespaces"].values()), listed
