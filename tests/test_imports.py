"""gait/ stays free of ROS, MuJoCo and CAN (DESIGN §3)."""

import subprocess
import sys

import pytest


@pytest.mark.slow  # a fresh interpreter
def test_gait_imports_no_ros_mujoco_can():
    code = ("import sys, pkgutil, importlib, gait\n"
            "for m in pkgutil.iter_modules(gait.__path__): importlib.import_module('gait.' + m.name)\n"
            "bad = sorted(n for n in sys.modules if n.split('.')[0] in "
            "{'rclpy', 'mujoco', 'can', 'rosidl_runtime_py', 'cantools'})\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
