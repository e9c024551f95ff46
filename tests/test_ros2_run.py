"""`ros2 run intermittent_walker <node>` layout, and a node started the way ros2 run starts it."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import run_python_json

rclpy = pytest.importorskip("rclpy")
from ament_index_python.packages import get_package_prefix, get_package_share_directory  # noqa: E402

NODES = ["energy_planner", "kick_controller", "phase_detector", "state_estimator", "swing_generator",
         "sim_bridge", "recorder", "hardware_bridge", "viz", "teleop"]


def _executable(name):
    return os.path.join(get_package_prefix("intermittent_walker"), "lib", "intermittent_walker", name)


@pytest.mark.parametrize("name", NODES)
def test_ament_index_finds_every_node(name):
    exe = _executable(name)
    assert os.access(exe, os.X_OK), exe
    share = get_package_share_directory("intermittent_walker")
    assert os.path.isfile(os.path.join(share, "package.xml"))
    assert os.path.isfile(os.path.join(share, "params", "gait.yaml"))


def _start(args, env=None):
    return subprocess.Popen([_executable("energy_planner"), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)


@pytest.mark.slow  # starts the node as ros2 run does
@pytest.mark.parametrize("executor_kind", ["events", "single"])
@pytest.mark.parametrize("stop_signal", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_node_runs_with_params_files_and_stops_cleanly(repo_root, ros, stop_signal, executor_kind):
    """On either executor (walker_ros.runtime.make_executor), Ctrl-C and SIGTERM end the node with status 0:
    rclpy 7.1.6's EventsExecutor.spin() would not return, the spin_once loop does."""
    params = ["--ros-args", "--params-file", str(repo_root / "params/robot.yaml"),
              "--params-file", str(repo_root / "params/gait.yaml"), "-p", "target_speed_mps:=0.35"]
    proc = _start(params, {**os.environ, "WALKER_EXECUTOR": executor_kind})
    try:
        def up() -> bool:
            assert proc.poll() is None, proc.communicate()
            return "energy_planner" in ros.node.get_node_names()

        assert ros.spin_until(up, timeout=20.0)
        proc.send_signal(stop_signal)
        assert proc.wait(timeout=20) == 0, proc.communicate()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


CTRL_C_PROBE = """
import json, os, signal, threading, time
# Python's own SIGINT handler, as a terminal's Ctrl-C finds it (CI may start us with SIGINT ignored)
signal.signal(signal.SIGINT, signal.default_int_handler)
from rclpy.node import Node
from walker_ros.runtime import run_node

done = []

def busy(seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        sum(range(1000))  # bytecodes: where Python runs a pending signal handler

class Probe(Node):
    def __init__(self):
        super().__init__("ctrl_c_probe")
        self.create_timer(0.05, self.tick)

    def tick(self):
        if not done:
            threading.Timer(0.1, os.kill, (os.getpid(), signal.SIGINT)).start()  # Ctrl-C, mid-callback
            busy(0.5)
            done.append("callback")

    def destroy_node(self):
        os.kill(os.getpid(), signal.SIGINT)  # a second Ctrl-C while stopping
        busy(0.3)
        done.append("destroy_node")
        super().destroy_node()

status = run_node(Probe, [])
try:
    os.kill(os.getpid(), signal.SIGINT)
    busy(0.1)
except KeyboardInterrupt:
    done.append("KeyboardInterrupt after")
print(json.dumps({"status": status, "done": done}))
"""


@pytest.mark.slow  # starts the node as ros2 run does
def test_ctrl_c_ends_a_node_between_callbacks_and_never_cuts_its_stop_short():
    """A Ctrl-C ends the spin at a callback's end (rclpy shuts the context down; no KeyboardInterrupt in
    the middle of the callback), a second Ctrl-C while the node stops (a bridge disabling its motors, the
    recorder closing its bag) does not cut destroy_node short, and Python's own handler is back after."""
    assert run_python_json(CTRL_C_PROBE) == {
        "status": 0, "done": ["callback", "destroy_node", "KeyboardInterrupt after"]}


CTRL_C_AT_START_UP = """
import json, os, signal
signal.signal(signal.SIGINT, signal.default_int_handler)
import rclpy
from rclpy.node import Node
from walker_ros.runtime import run_node

real_init, made = rclpy.init, []

def slow_init(*args, **kwargs):  # a Ctrl-C while rcl_init runs, before rclpy's handler is in
    os.kill(os.getpid(), signal.SIGINT)
    real_init(*args, **kwargs)

rclpy.init = slow_init

class Probe(Node):
    def __init__(self):
        super().__init__("start_up_probe")
        made.append("node")
        self.create_timer(2.0, rclpy.try_shutdown)  # were the Ctrl-C lost, the test still ends

print(json.dumps({"status": run_node(Probe, []), "made": made}))
"""


@pytest.mark.slow  # starts the node as ros2 run does
def test_ctrl_c_during_start_up_ends_the_process():
    """A Ctrl-C while ``rclpy.init`` runs (rclpy's handler not in yet) ends start-up at once, as it did
    before the node's Ctrl-C guard: the node is never made."""
    assert run_python_json(CTRL_C_AT_START_UP) == {"status": 0, "made": []}


SIGINT_IN_IMPORTS = """
import os, signal
os.kill(os.getpid(), signal.SIGINT)  # the Ctrl-C arrives while this module is still being imported
import time
time.sleep(5)  # (numpy and rclpy take this long on a busy machine) -- never reached
def main(argv):
    raise AssertionError("main ran after a Ctrl-C during the imports")
"""


def test_a_ctrl_c_during_the_imports_ends_the_node_cleanly(tmp_path):
    """Issue 20: under ``ros2 launch`` a Ctrl-C while a node was still importing (the graph not yet up)
    killed it by the signal itself: a KeyboardInterrupt nothing caught, exit status -2, "process has died".
    walker_ros.start, the entry of every node, ends it with status 0 and no traceback."""
    (tmp_path / "importing_node.py").write_text(SIGINT_IN_IMPORTS)
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    proc = subprocess.run([sys.executable, "-m", "walker_ros.start", "importing_node"], env=env,
                          capture_output=True, text=True, timeout=60,
                          preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    assert (proc.returncode, proc.stderr) == (0, "")


@pytest.mark.slow  # starts the node as ros2 run does, five times
@pytest.mark.parametrize("after", ["walker_ros.start", "numpy", "rclpy", "nodes._base", "up"])
def test_a_ctrl_c_at_any_moment_of_start_up_stops_a_node_cleanly(after, ros):
    """The installed node (resource/lib, as ros2 run and ros2 launch start it) signalled once it has
    imported ``after`` (told by ``python -X importtime``, which reports each import as it completes; "up":
    once it is on the ROS graph): exit status 0, never a traceback, whichever moment it is."""
    import threading

    script = Path(__file__).resolve().parents[1] / "resource" / "lib" / "kick_controller"
    proc = subprocess.Popen([sys.executable, "-X", "importtime", str(script)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = threading.Timer(120.0, proc.kill)  # the moment never came: the assertion below says so
    deadline.start()
    err = ""
    try:
        if after == "up":
            threading.Thread(target=proc.stderr.read, daemon=True).start()  # keep the pipe flowing
            assert ros.spin_until(lambda: "kick_controller" in ros.node.get_node_names(), timeout=120.0)
        else:
            for line in proc.stderr:
                if line.startswith("import time:") and line.split("|")[-1].strip() == after:
                    break
        proc.send_signal(signal.SIGINT)
        if after != "up":
            err = proc.communicate(timeout=60)[1]
        else:
            proc.wait(timeout=60)
    finally:
        deadline.cancel()
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0 and "Traceback" not in err, (after, proc.returncode, err[-2000:])


def _run_to_exit(args, env=None) -> tuple[int, str]:
    """Start the node, wait for it to exit (killed after 30 s); its exit status and stderr."""
    proc = _start(args, env)
    try:
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode, err


@pytest.mark.slow  # starts the node as ros2 run does
def test_bad_params_file_names_the_key(tmp_path):
    bad = tmp_path / "gait.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    la_iv_m: 2.0\n")
    status, err = _run_to_exit(["--ros-args", "--params-file", str(bad)])
    assert status == 2
    assert "la_iv_m: stride 2.0 m is longer than two legs" in err


@pytest.mark.slow  # starts the node as ros2 run does
def test_an_unknown_executor_is_named():
    status, err = _run_to_exit([], {**os.environ, "WALKER_EXECUTOR": "multi"})
    assert status == 2
    assert "WALKER_EXECUTOR='multi': use 'events' (the default) or 'single'" in err


def test_the_launch_file_starts_executables_that_exist(repo_root, monkeypatch):
    """launch/launch_ros are not on PyPI, so the file runs here against stand-ins of the four names it
    imports from them (it was run against ros2/launch and ros2/launch_ros, branch jazzy): for robot:=sim
    and robot:=can it must start the five controllers and the bridge, each an executable the package
    installs, with the params files that exist."""
    import importlib.util
    import types

    share = get_package_share_directory("intermittent_walker")
    assert os.path.isfile(os.path.join(share, "launch", "walker.launch.py"))
    args = {}

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return args[self.name]

    class Node:
        def __init__(self, **kwargs):
            self.kwargs = kwargs

    stand_ins = {"launch": {"LaunchDescription": list},
                 "launch.actions": {"DeclareLaunchArgument": dict, "OpaqueFunction": dict},
                 "launch.substitutions": {"LaunchConfiguration": LaunchConfiguration},
                 "launch_ros": {}, "launch_ros.actions": {"Node": Node}}
    for name, attrs in stand_ins.items():
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**attrs))
    spec = importlib.util.spec_from_file_location("walker_launch", repo_root / "launch" / "walker.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    from msgs_py.topics import CONTROLLERS

    for robot, bridge, extra in (("sim", "sim_bridge", ()), ("can", "hardware_bridge", ()),
                                 ("sim", "sim_bridge", ("viz",)), ("can", "hardware_bridge", ("teleop",))):
        args.update(robot=robot, params_dir=os.path.join(share, "params"), target_speed="", can_config="",
                    viz=str("viz" in extra).lower(), teleop=str("teleop" in extra).lower())
        nodes = [n.kwargs for n in module._nodes(None)]
        assert [n["executable"] for n in nodes] == [*CONTROLLERS, bridge, *extra]
        for node in nodes:
            assert node["package"] == "intermittent_walker" and os.access(_executable(node["executable"]),
                                                                          os.X_OK), node
            for param in node["parameters"]:
                assert isinstance(param, dict) or os.path.isfile(param), param
