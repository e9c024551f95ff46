"""The trial video: recorded joint positions replayed into the MuJoCo model and rendered offscreen, never in
the control loop (issue 18 item 7).

:func:`render` takes the ``/joint_states`` positions of a trial (sim time, joint -> position: the sensed
joints of sim_bridge.sim, boom included), sets them as the model's ``qpos`` at ``fps`` frames per second of
sim time (the newest sample at or before each frame), and renders each frame with a side camera that
follows the torso: ``video.mp4`` (H.264, yuv420p, through imageio-ffmpeg's ffmpeg) and ``poster.png`` (the
frame at the middle of the trial). The plant is not simulated: the video shows what was recorded.

Rendering needs an OpenGL context: EGL where a GPU is (``/dev/dri/renderD*``), else OSMesa (Debian
``libosmesa6``); ``MUJOCO_GL`` chooses otherwise. MuJoCo reads it when it is first imported, so the
rendering runs in a process of its own (:func:`main`, ``python -m sim_bridge.video``), which trials.video
starts.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["FPS", "gl_backend", "main", "render"]

FPS = 30
WIDTH, HEIGHT = 640, 368  # multiples of 16, as H.264's macroblocks want
CAMERA_DISTANCE_M = 1.6
CAMERA_ELEVATION_DEG = -8.0
CAMERA_AZIMUTH_DEG = 90.0  # looking along +y: x (forward) to the right of the picture


def gl_backend() -> str:
    """The MuJoCo GL backend to render with: ``MUJOCO_GL`` if set, else egl with a GPU, else osmesa."""
    return os.environ.get("MUJOCO_GL") or ("egl" if glob.glob("/dev/dri/renderD*") else "osmesa")


def frame_indices(times: np.ndarray, fps: int = FPS) -> np.ndarray:
    """For each frame at ``fps`` of sim time from the first sample, the index of the newest sample at or
    before it (``times`` ascending)."""
    if len(times) == 0:
        return np.zeros(0, dtype=int)
    frames = np.arange(times[0], times[-1] + 1e-9, 1.0 / fps)
    return np.searchsorted(times, frames + 1e-9, side="right") - 1


def _decorate(spec) -> None:
    """A checkered floor (the walking shows against it) and a sky, for the picture only."""
    import mujoco

    spec.add_texture(name="walker_checker", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                     rgb1=[0.62, 0.64, 0.68], rgb2=[0.5, 0.52, 0.56])
    spec.add_texture(name="walker_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, width=256, height=256,
                     rgb1=[0.75, 0.85, 0.95], rgb2=[0.25, 0.3, 0.4])
    material = spec.add_material(name="walker_floor")
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "walker_checker"
    material.texrepeat = [8, 8]
    material.texuniform = True
    spec.geom("floor").material = "walker_floor"


def render(times: Sequence[float], positions: Mapping[str, Sequence[float]], out_dir: str | Path, *,
           terrain: str = "flat", fps: int = FPS, width: int = WIDTH, height: int = HEIGHT) -> dict:
    """Write ``video.mp4`` and ``poster.png`` into ``out_dir``; returns what it wrote (paths, frames, fps,
    size, bytes, render time). ``positions``: joint -> one position per time; joints the model lacks are
    ValueError, as is an empty recording. MuJoCo must be importable with a working ``MUJOCO_GL``."""
    import imageio.v3 as iio
    import imageio_ffmpeg
    import mujoco

    from gait.terrain import Terrain

    from .sim import SCENE, SENSED_JOINTS, _compile

    times = np.asarray(times, float)
    if len(times) == 0:
        raise ValueError("no joint states to render")
    missing = [j for j in SENSED_JOINTS if j not in positions]
    if missing:
        raise ValueError(f"the recording lacks joint(s) {', '.join(missing)}")
    started = time.monotonic()
    model = _compile(SCENE, Terrain.parse(terrain), decorate=_decorate)
    model.vis.global_.offwidth, model.vis.global_.offheight = max(width, 640), max(height, 480)
    data = mujoco.MjData(model)
    adr = {j: int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j)])
           for j in SENSED_JOINTS}
    columns = {j: np.asarray(positions[j], float) for j in SENSED_JOINTS}
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.distance, camera.azimuth, camera.elevation = (CAMERA_DISTANCE_M, CAMERA_AZIMUTH_DEG,
                                                         CAMERA_ELEVATION_DEG)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    video, poster = out / "video.mp4", out / "poster.png"
    indices = frame_indices(times, fps)
    middle = len(indices) // 2
    renderer = mujoco.Renderer(model, height, width)
    writer = imageio_ffmpeg.write_frames(str(video), (width, height), fps=fps, codec="libx264",
                                         pix_fmt_out="yuv420p", quality=7, macro_block_size=16,
                                         ffmpeg_log_level="error")
    writer.send(None)
    try:
        for k, i in enumerate(indices):
            for j, a in adr.items():
                data.qpos[a] = columns[j][i]
            mujoco.mj_forward(model, data)
            camera.lookat[:] = (data.xpos[torso][0], 0.0, 0.3)  # follow the torso along x, at a fixed height
            renderer.update_scene(data, camera)
            pixels = renderer.render()
            writer.send(np.ascontiguousarray(pixels))
            if k == middle:
                iio.imwrite(poster, pixels)
    finally:
        writer.close()
        renderer.close()
    return {"video": str(video), "poster": str(poster), "frames": len(indices), "fps": fps,
            "width": width, "height": height, "bytes": video.stat().st_size,
            "render_s": round(time.monotonic() - started, 2), "gl": os.environ.get("MUJOCO_GL", "")}


def main(argv: list[str] | None = None) -> int:
    """``python -m sim_bridge.video SAMPLES.npz OUT_DIR [--terrain T]``: the npz holds ``t`` (s) and one
    array per joint; prints what :func:`render` wrote as JSON."""
    ap = argparse.ArgumentParser(prog="python -m sim_bridge.video", description=__doc__.splitlines()[0])
    ap.add_argument("samples", type=Path, help=".npz of t (s) and one array per joint")
    ap.add_argument("out", type=Path, help="directory for video.mp4 and poster.png")
    ap.add_argument("--terrain", default="flat", help="the trial's terrain (gait.terrain), for the scene")
    ap.add_argument("--fps", type=int, default=FPS)
    args = ap.parse_args(argv)
    os.environ["MUJOCO_GL"] = gl_backend()  # before MuJoCo is first imported (in render)
    with np.load(args.samples) as npz:
        times = npz["t"]
        positions = {k: npz[k] for k in npz.files if k != "t"}
    try:
        info = render(times, positions, args.out, terrain=args.terrain, fps=args.fps)
    except Exception as err:  # noqa: BLE001 - this process's one job: any failure is its answer, named
        # (no GL: MuJoCo's FatalError or PyOpenGL's ImportError; ffmpeg's OSError; a bad recording)
        print(f"video ({os.environ['MUJOCO_GL']}): {type(err).__name__}: {err}", file=sys.stderr)
        return 1
    print(json.dumps(info))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
