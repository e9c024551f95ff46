"""A trial's video from its bag: the recorded ``/joint_states`` rendered by sim_bridge.video in a process of
its own (MuJoCo picks its GL backend when first imported; the caller may have MuJoCo loaded already)."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from msgs_py.topics import JOINT_STATES
from trials.bag import read_bag

__all__ = ["VideoError", "joint_positions", "video_from_bag"]

RENDER_TIMEOUT_S = 1800


class VideoError(RuntimeError):
    """The video could not be made; the message says why (no joint states, no GL, ffmpeg)."""


def joint_positions(bag: str | Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The ``/joint_states`` of a bag: sample times (s, from the headers) and joint -> positions."""
    messages, _ = read_bag(bag, [JOINT_STATES])
    samples = [m.msg for m in messages if m.topic == JOINT_STATES]
    if not samples:
        raise VideoError(f"{bag}: no {JOINT_STATES} to render")
    samples.sort(key=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec))
    times = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in samples])
    columns: dict[str, list[float]] = {}
    for k, m in enumerate(samples):
        if len(m.position) != len(m.name):
            raise VideoError(f"{bag}: a {JOINT_STATES} message has {len(m.name)} names and "
                             f"{len(m.position)} positions")
        for name, value in zip(m.name, m.position, strict=True):
            columns.setdefault(name, [np.nan] * len(samples))[k] = float(value)
    return times, {name: np.array(v) for name, v in columns.items()}


def video_from_bag(bag: str | Path, out_dir: str | Path, terrain: str = "flat") -> dict:
    """Render ``video.mp4`` and ``poster.png`` of ``bag`` into ``out_dir`` (sim_bridge.video.render's
    answer); VideoError with the renderer's own message if it fails."""
    times, positions = joint_positions(bag)
    with tempfile.TemporaryDirectory(prefix="walker_video_") as tmp:
        samples = Path(tmp) / "joint_states.npz"
        np.savez(samples, t=times, **positions)
        command = [sys.executable, "-m", "sim_bridge.video", str(samples), str(out_dir), "--terrain", terrain]
        try:
            proc = subprocess.run(command, capture_output=True, text=True, timeout=RENDER_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            raise VideoError(f"rendering took longer than {RENDER_TIMEOUT_S} s") from None
    if proc.returncode != 0:
        raise VideoError(proc.stderr.strip()[-2000:] or f"the renderer exited with {proc.returncode}")
    try:
        return json.loads(proc.stdout.strip().splitlines()[-1])  # its answer is its last line
    except (IndexError, ValueError) as err:
        raise VideoError(f"the renderer's answer is not JSON ({err}): {proc.stdout[-500:]!r}") from None
