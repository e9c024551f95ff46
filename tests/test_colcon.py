"""The package builds in a colcon workspace, as on a full ROS 2 Jazzy install, with the ros2 run layout."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.slow  # runs colcon build
def test_colcon_build_installs_the_ros2_run_layout(repo_root, tmp_path):
    colcon = shutil.which("colcon") or str(Path(sys.executable).with_name("colcon"))
    if not Path(colcon).exists():
        pytest.skip("colcon is not installed (pip install -e '.[dev]')")
    files = subprocess.run(["git", "ls-files", "-z"], cwd=repo_root, capture_output=True, check=True).stdout
    src = tmp_path / "src" / "intermittent_walker"
    for rel in filter(None, files.decode().split("\0")):
        if (repo_root / rel).is_file():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(repo_root / rel, src / rel)
    # the ROS package and the interface package inside it, as the README tells a full ROS install to;
    # CMake finds ament and the rosidl generators in the venv (a sourced ROS setup on a full install)
    env = dict(os.environ, CMAKE_PREFIX_PATH=sys.prefix)
    out = subprocess.run([colcon, "build", "--base-paths", "src/intermittent_walker",
                          "src/intermittent_walker/interfaces/walker_interfaces",
                          "--event-handlers", "console_direct-"], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    prefix = tmp_path / "install" / "intermittent_walker"
    assert (prefix / "share/ament_index/resource_index/packages/intermittent_walker").is_file()
    assert (prefix / "share/intermittent_walker/package.xml").is_file()
    for node in ("state_estimator", "phase_detector", "energy_planner", "kick_controller", "swing_generator"):
        exe = prefix / "lib/intermittent_walker" / node
        assert exe.is_file() and exe.stat().st_mode & 0o111, node
    # the colcon install finds its own params and CAN config from any directory, with no WALKER_PARAMS_DIR
    # or AMENT_PREFIX_PATH: the installed modules first on the path, then the dev venv for the dependencies
    site = next(prefix.glob("lib/python3*/site-packages"))
    env = {k: v for k, v in os.environ.items() if k not in ("WALKER_PARAMS_DIR", "AMENT_PREFIX_PATH")}
    env["PYTHONPATH"] = str(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    out = subprocess.run([sys.executable, "-c", "import walker_config, hardware_bridge.config as c; "
                          "print(walker_config.__file__); print(walker_config.params_dir()); "
                          "print(c.load_can_config().source)"],
                         cwd=elsewhere, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-3000:]
    module, params, can = out.stdout.split()
    share = prefix / "share" / "intermittent_walker" / "params"
    assert module.startswith(str(site)) and params == str(share) and can == str(share / "can.yaml")

    # the interface package: its definitions in share/, and its messages import from the install
    iface = tmp_path / "install" / "walker_interfaces"
    assert (iface / "share/walker_interfaces/msg/WalkerState.msg").is_file()
    iface_site = next(iface.glob("lib/python3*/site-packages"))
    env = dict(os.environ, PYTHONPATH=f"{iface_site}{os.pathsep}{site}",
               LD_LIBRARY_PATH=f"{iface / 'lib'}{os.pathsep}{os.environ.get('LD_LIBRARY_PATH', '')}")
    out = subprocess.run([sys.executable, "-c", "import walker_interfaces.msg as m; print(m.__file__); "
                          "print(list(m.WalkerPhase.get_fields_and_field_types()))"],
                         cwd=elsewhere, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.splitlines()[0].startswith(str(iface)) and "contact_event" in out.stdout
