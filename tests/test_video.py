"""The trial video (issue 18 item 7): recorded joint states replayed into the MuJoCo model offscreen, at
30 fps of sim time, with a camera that follows the torso; an mp4 that imageio reads back, and a poster."""

from __future__ import annotations

import json
import subprocess
import sys

import imageio.v3 as iio
import numpy as np
import pytest
from conftest import stop_process

from sim_bridge.sim import WalkerSim
from sim_bridge.video import FPS, frame_indices, render


def test_each_frame_shows_the_newest_sample_at_or_before_it():
    times = np.arange(0.0, 1.0, 0.001)  # 1 kHz for 1 s
    idx = frame_indices(times)
    assert len(idx) == 30  # 0, 1/30, ..., 29/30 s
    assert all(times[i] <= k / FPS + 1e-9 < times[i] + 0.001 for k, i in enumerate(idx))
    assert list(frame_indices(np.array([0.0, 0.5]))) == [0] * 15 + [1]


def walk_positions(seconds: float):
    """A made-up recording at 1 kHz: the standing pose moving forward, the legs scissoring."""
    standing = WalkerSim().sensors().position
    times = np.arange(0.0, seconds, 0.001)
    columns = {j: np.full(len(times), v) for j, v in standing.items()}
    columns["boom_x"] = standing["boom_x"] + 0.3 * times
    columns["left_hip"] = 0.3 * np.sin(2 * np.pi * times)
    columns["right_hip"] = -columns["left_hip"]
    return times, columns


def test_a_render_is_an_mp4_at_30_fps_whose_frames_change(tmp_path, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    times, positions = walk_positions(0.6)
    samples = tmp_path / "s.npz"
    np.savez(samples, t=times, **positions)
    proc = subprocess.Popen([sys.executable, "-m", "sim_bridge.video", str(samples), str(tmp_path / "out")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=300)
    finally:
        stop_process(proc)
    assert proc.returncode == 0, err
    info = json.loads(out)
    assert info["frames"] == len(frame_indices(times)) and info["fps"] == 30
    frames = iio.imread(info["video"])
    meta = iio.immeta(info["video"])
    assert meta["fps"] >= 25 and frames.shape == (info["frames"], 368, 640, 3)
    assert np.abs(frames[0].astype(int) - frames[len(frames) // 2].astype(int)).mean() > 1.0  # it moved
    poster = iio.imread(info["poster"])
    assert poster.shape == (368, 640, 3) and poster.std() > 10  # a picture, not a blank


def test_a_recording_without_the_model_joints_is_refused(tmp_path):
    with pytest.raises(ValueError, match="lacks joint"):
        render([0.0], {"left_hip": [0.0]}, tmp_path)
