"""CAN-in-the-loop (issue 6 acceptance): the walker graph drives the emulated robot through the hardware
bridge's real CAN code path (hardware_bridge.bridge_node with ``emulate``), and killing the controller
mid-walk puts every joint into damping within 2 periods -- as the emulated motors see it on the bus.

The bridge runs in the repetition's process (python-can's virtual bus is in-process, so the emulator is
there too); the controllers run as ``walker graph --composed`` (one process: "the controller"), killed
with SIGKILL at a different sim time in each repetition. Each repetition has a ROS domain of its own: a
killed process's endpoints stay on the graph until DDS's lease runs out, and the bridge (rightly) refuses
commands while two publishers share a controller's name.

Each repetition runs in a process of its own (this file, run as a script), which prints its result and
then leaves with ``os._exit`` once the motors are disabled and the buses closed, without deleting its DDS
participant. That deletion, after a peer was SIGKILLed, segfaults now and then in Fast DDS 2.14 (the
Jazzy wheels): ``SharedMemChannelResource::release`` locks a mutex in a shared-memory port segment that
is no longer mapped (seen in CI and in 2 of 3 local runs of the 20 repetitions, from core dumps). The
crash is in the middleware's teardown, after the measurement; a process per repetition keeps it from
taking pytest down, and is what a robot runs anyway: the bridge is its own process.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import RosProbe

rclpy = pytest.importorskip("rclpy")
from rclpy.parameter import Parameter  # noqa: E402

from hardware_bridge.bridge_node import HardwareBridge  # noqa: E402
from hardware_bridge.safety import State  # noqa: E402
from walker_ros.processes import exit_with_result, remove_orphan_shm, shm_files  # noqa: E402

#: 5 in the suite, to keep the CI run short (it was 20, the figure of the issue that made it, then 10;
#: bench/fault_matrix.py runs this kill 10 times for each of the five controllers, separately);
#: WALKER_CAN_KILL_REPS=20 for the old figure
REPETITIONS = int(os.environ.get("WALKER_CAN_KILL_REPS", "5"))
PERIOD_S = 0.001


def _graph(repo_root, log, domain: int):
    """The controller: one process, in the repetition's process group (the test ends that group)."""
    return subprocess.Popen(
        [sys.executable, "-m", "trials.cli", "graph", "--composed", "--ros-args", "-p", "use_sim_time:=true",
         "-p", "target_speed_mps:=0.3"], cwd=repo_root, stdout=log, stderr=subprocess.STDOUT,
        env={**os.environ, "ROS_DOMAIN_ID": str(domain)})


def _domain(rep: int) -> int:
    """200..231: outside the range of the test runs' own domains (conftest: 100..199), so no other run's
    graph or recorder shares a repetition's domain; spread by this run's own domain and the repetition."""
    own = int(os.environ["ROS_DOMAIN_ID"])
    return 200 + (own + rep) % 32


def _kill(proc) -> None:
    if proc.poll() is None:
        proc.kill()  # SIGKILL: the controller crashes
    proc.wait(timeout=20)


def _bridge(ros) -> HardwareBridge:
    params = {"emulate": True, "mode": "lockstep", "start_paused": True, "arm_ramp_s": 0.0,
              "control_period_s": PERIOD_S, "lockstep_timeout_s": 5.0, "use_sim_time": True}
    bridge = HardwareBridge(context=ros.context,
                            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    ros.add(bridge)
    return bridge


def _healthy(bridge) -> bool:
    """True, or the assertion naming why the bridge faulted (checked at every turn of a wait)."""
    assert bridge.core.state not in (State.FAULT, State.ESTOP), bridge.core.safety.reason
    return True


def _one_repetition(repo_root: Path, log_dir: Path, rep: int, domain: int) -> dict[str, int]:
    """Walk, kill the controller at a rep-dependent sim time, return joint -> periods from the last command
    the bridge took to the first damping frame its motor got. Runs in the repetition's process."""
    kill_at_s = 0.6 + 0.1 * rep  # mid-walk: from the first single support to the 4th step
    ros = RosProbe(domain)
    bridge = _bridge(ros)
    emulator = bridge.emulator
    joints = list(bridge.core.config.joints)
    sources = bridge.params.allowlist
    with open(log_dir / f"graph_{rep}.log", "w") as log:
        graph = _graph(repo_root, log, domain)
        try:
            assert ros.spin_until(lambda: _healthy(bridge) and all(s in bridge.gate.latest for s in sources),
                                  60.0, bridge=bridge), \
                f"rep {rep}: the controllers did not come up (see {log.name})"
            ok, why = bridge.core.arm()
            assert ok, why
            bridge.paused = False
            assert ros.spin_until(lambda: _healthy(bridge) and bridge.sim.time_s >= kill_at_s, 120.0,
                                  bridge=bridge), \
                f"rep {rep}: sim time stuck at {bridge.sim.time_s:.3f} s"
            torso_z = bridge.sim.torso_pose()[0][2]
            assert torso_z > 0.4, f"rep {rep}: the robot was not walking (torso at {torso_z:.3f} m)"
            assert bridge.core.state is State.ACTIVE, f"rep {rep}: {bridge.core.safety.reason}"
            _kill(graph)
            # the robot's time stands still while the bridge waits: walking, wait long for a busy machine;
            # with the controller dead, let each period pass quickly (every one is a missed period)
            bridge.set_parameters([Parameter("lockstep_timeout_s", value=0.05)])
            damped = lambda: all(j in emulator.damping_cycle for j in joints)  # noqa: E731
            assert ros.spin_until(lambda: _healthy(bridge) and damped(), 30.0, bridge=bridge), \
                f"rep {rep}: not every motor damped: {emulator.damping_cycle} ({bridge.core.safety.reason})"
            assert bridge.core.state is State.DAMPING and "watchdog" in bridge.core.safety.reason
            last = bridge.core.safety.last_command_tick
            return {j: emulator.damping_cycle[j] - last for j in joints}
        finally:
            _kill(graph)
            bridge.core.close()  # as the bridge's destroy_node does: every motor disabled, buses closed
            emulator.stop()


def _run_repetition(repo_root: Path, log_dir: Path, rep: int) -> dict[str, int]:
    """Run one repetition in its own process (and process group: it and its controller end with it)."""
    err_path = log_dir / f"repetition_{rep}.log"
    with open(err_path, "w") as err:
        proc = subprocess.Popen([sys.executable, __file__, str(rep), str(_domain(rep)), str(log_dir)],
                                cwd=repo_root, stdout=subprocess.PIPE, stderr=err, text=True,
                                start_new_session=True)
        try:
            out, _ = proc.communicate(timeout=300)
        except subprocess.TimeoutExpired:
            out = ""  # ended below: the assertion then shows its log
        finally:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
    tail = "\n".join(err_path.read_text().splitlines()[-30:])
    assert proc.returncode == 0, f"rep {rep} exited with {proc.returncode}:\n{tail}"
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.slow
def test_killing_the_controller_mid_walk_damps_every_joint_within_two_periods(repo_root, tmp_path):
    shm_before = shm_files()
    try:
        results = [_run_repetition(repo_root, tmp_path, rep) for rep in range(REPETITIONS)]
    finally:
        remove_orphan_shm(shm_before)
    worst = max(max(r.values()) for r in results)
    print(f"periods from the last command to damping, worst of {REPETITIONS} repetitions x 4 joints: {worst}")
    assert all(1 <= p <= 2 for r in results for p in r.values()), results


def _repetition_main(rep: int, domain: int, log_dir: str) -> None:
    """A repetition's process: its result as the last line of stdout, then os._exit (module docstring)."""
    exit_with_result(lambda: _one_repetition(Path(__file__).resolve().parents[1], Path(log_dir), rep, domain))


if __name__ == "__main__":
    _repetition_main(int(sys.argv[1]), int(sys.argv[2]), sys.argv[3])
