"""Where the project's installed data live: the params/ YAML files (robot, gait, sim, swing, can).

One lookup serves the ``walker`` CLI, every node and the hardware bridge, from any working directory:

1. ``WALKER_PARAMS_DIR``, when set (an override: a lab's own copy of the files);
2. the checkout's ``params/`` (an editable install, or the tree itself on ``sys.path``);
3. ``<prefix>/share/intermittent_walker/params`` of the prefix this package is installed under (a plain
   ``pip install .`` into a venv, or ``colcon build``'s ``install/intermittent_walker``): found from this
   file's own path, so no environment variable is needed;
4. the ament index (``AMENT_PREFIX_PATH``), for an install whose package files and share/ were split.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["DEFAULT_PARAMS", "PACKAGE", "can_config", "params_dir", "params_file"]

PACKAGE = "intermittent_walker"  # the ROS package name: share/<PACKAGE>/, lib/<PACKAGE>/
#: the default --params-file list of the controllers (walker trial, sweep, graph)
DEFAULT_PARAMS = ("robot.yaml", "gait.yaml", "swing.yaml")
_CHECKOUT = Path(__file__).resolve().parents[1] / "params"
# <prefix>/lib/pythonX.Y/site-packages/walker_config/data.py -> <prefix>
_PREFIX = Path(__file__).resolve().parents[4] if len(Path(__file__).resolve().parents) > 4 else None


def _candidates() -> list[Path]:
    found = [_CHECKOUT]
    if _PREFIX is not None:
        found.append(_PREFIX / "share" / PACKAGE / "params")
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            found.append(Path(prefix) / "share" / PACKAGE / "params")
    return found


def params_dir() -> Path:
    """The params/ folder (see the module docstring for the order); FileNotFoundError naming every place
    looked in when there is none."""
    override = os.environ.get("WALKER_PARAMS_DIR")
    if override:
        return Path(override)
    candidates = _candidates()
    for path in candidates:
        if (path / "robot.yaml").is_file():
            return path
    raise FileNotFoundError("no params/ folder with robot.yaml in " + ", ".join(map(str, candidates))
                            + "; reinstall intermittent-walker or set WALKER_PARAMS_DIR")


def params_file(name: str) -> Path:
    """``params_dir() / name``."""
    return params_dir() / name


def can_config() -> Path:
    """The default CAN configuration, ``params/can.yaml``."""
    return params_file("can.yaml")
