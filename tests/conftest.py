"""Test-session setup shared by every test.

Network safety (DESIGN §5): DDS discovery must never leave the loopback interface, and each test run uses
its own ROS domain so parallel runs (and a developer's own graph) do not see each other. These variables are
set at import time, before any test module can import rclpy.
"""

from __future__ import annotations

import contextlib
import importlib.util
import os
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

REPO_ROOT = Path(__file__).resolve().parent.parent

# Forced, not setdefault: a developer shell with SUBNET/SYSTEM_DEFAULT discovery must not leak into tests.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# Per-run domain (100..199) unless the caller pins one with WALKER_TEST_DOMAIN_ID; the workers of one
# pytest-xdist run (`make test`: gw0, gw1) take consecutive ones, counted from their parent's pid.
_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
_RUN = os.getppid() + int(_WORKER[2:]) if _WORKER.startswith("gw") else os.getpid()
os.environ["ROS_DOMAIN_ID"] = os.environ.get("WALKER_TEST_DOMAIN_ID") or str(100 + _RUN % 100)
os.environ["MPLBACKEND"] = "Agg"

# Property tests check behaviour, not this shared machine's speed: no per-example deadline and no "too
# slow" health check (the quick tests run on two workers beside each other, `make test`).
settings.register_profile("walker", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("walker")

# The editable install normally makes the project importable; fall back to the repo root (e.g. plain `pytest`
# from a checkout whose new top-level package is not yet known to the editable finder).
if any(
    (REPO_ROOT / pkg / "__init__.py").is_file() and importlib.util.find_spec(pkg) is None
    for pkg in ("gait", "walker_config", "msgs_py", "walker_ros", "nodes", "sim_bridge", "hardware_bridge",
                "trials")
):
    sys.path.insert(0, str(REPO_ROOT))


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """Absolute path of the repository root."""
    return REPO_ROOT


class RosProbe:
    """A private rclpy context with a ``probe`` node and one executor, for tests that talk to nodes;
    ``domain_id``: another ROS domain than the run's."""

    def __init__(self, domain_id: int | None = None):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("probe", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._nodes = [self.node]

    def add(self, *nodes):
        for n in nodes:
            self.executor.add_node(n)
            self._nodes.append(n)
        return nodes[0] if len(nodes) == 1 else nodes

    def spin_until(self, cond, timeout: float = 10.0, *, bridge=None) -> bool:
        """Spin until ``cond()`` holds or ``timeout`` s pass; return ``cond()`` (a bound, not a timing).
        The probe's executor runs the callbacks; with ``bridge`` (a sim or hardware bridge on this
        executor) each turn is the bridge's own loop, ``bridge.spin_once``, which also steps its robot.
        The one wait of the tests: they wait for what they check (a count, a state), never for a time."""
        import time

        end = time.monotonic() + timeout
        while not cond() and time.monotonic() < end:
            if bridge is None:
                self.executor.spin_once(timeout_sec=0.01)
            else:
                bridge.spin_once(self.executor, timeout_sec=0.01)
        return bool(cond())

    def close(self):
        self.executor.shutdown()
        for n in reversed(self._nodes):
            n.destroy_node()
        self._rclpy.try_shutdown(context=self.context)


@pytest.fixture
def ros():
    """A RosProbe, torn down after the test (also on failure)."""
    pytest.importorskip("rclpy")
    probe = RosProbe()
    try:
        yield probe
    finally:
        probe.close()


def stop_process(proc, timeout: float = 20.0) -> None:
    """End a child we started: SIGINT (a clean ROS shutdown), then SIGTERM and SIGKILL if it has not exited
    in ``timeout`` (walker_ros.processes.stop, the project's one way to stop a child)."""
    from walker_ros.processes import stop

    stop([proc], grace_s=timeout)


def run_json(repo_root, *argv: str, timeout_s: float):
    """``python argv...`` from the repo root -- a bench or a ``walker`` command with ``--json`` -- and its
    JSON document (stdout holds only that); it must exit 0 (the message is its stderr's tail). Stopped by
    its PID on the way out, also when the test fails or the deadline passes."""
    import json
    import subprocess

    proc = subprocess.Popen([sys.executable, *argv], cwd=repo_root, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    finally:
        stop_process(proc, timeout=30)
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out)


@contextlib.contextmanager
def cpu_hog(n: int | None = None):
    """``n`` busy-loop processes of the test's own (default: one per CPU), at the test's own priority, for
    the ``with`` block; ended by their PIDs afterwards, also when the block fails."""
    import subprocess

    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
             for _ in range(n or os.cpu_count() or 2)]
    try:
        yield procs
    finally:
        for proc in procs:
            proc.kill()
        for proc in procs:
            proc.wait(timeout=30)


def run_python_json(code: str):
    """Run ``code`` in a fresh interpreter (its own process, threads, scheduling and signal handlers) and
    return the JSON it prints; the assertion shows its stderr if it fails."""
    import json
    import subprocess

    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def joint_state_stamps(messages) -> list[tuple[int, int]]:
    """The header stamps (sec, nanosec) of the ``/joint_states`` among ``trials.bag.read_bag``'s
    messages, in bag order."""
    return [(m.msg.header.stamp.sec, m.msg.header.stamp.nanosec) for m in messages
            if m.topic == "/joint_states"]
