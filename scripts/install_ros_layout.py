"""Install the ROS 2 layout of [tool.setuptools.data-files] into the running interpreter's prefix.

An editable install (`pip install -e`) does not install data files, yet `ros2 run` needs the ament index
marker and the executables under `<prefix>/lib/intermittent_walker/`. This copies exactly what
pyproject.toml lists (the same table a wheel or a colcon build installs), keeping the executable bit,
and removes files of ours that the table no longer lists. Run with the venv's python; idempotent.
"""

from __future__ import annotations

import shutil
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    table = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["data-files"]
    prefix = Path(sys.prefix)
    installed = 0
    for dest, sources in table.items():
        target = prefix / dest
        target.mkdir(parents=True, exist_ok=True)
        wanted = set()
        for src in sources:
            src_path = ROOT / src
            if not src_path.is_file():
                print(f"install_ros_layout: {src} listed in pyproject.toml is missing", file=sys.stderr)
                return 1
            shutil.copy2(src_path, target / src_path.name)
            wanted.add(src_path.name)
            installed += 1
        if dest == "lib/intermittent_walker":  # our own folder: drop executables of removed nodes
            for stale in target.iterdir():
                if stale.name not in wanted:
                    stale.unlink()
    print(f"install_ros_layout: {installed} files under {prefix}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
