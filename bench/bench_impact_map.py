"""The touchdown impact map (gait.impact, seed 2 A.20) against the MuJoCo robot, over N steps of walking.

The ROS-free controller (gait.controller, as trials.batch runs it) walks the MJCF robot. At each
touchdown -- the physics step at which the swing foot's contact with the floor appears -- the speeds just
before it go through the impact map, with the series springs (the model of our robot) and with them
locked (the rigid-legged impact); the prediction is compared with MuJoCo a few physics steps later: the
hip velocity, the landing spring's compression rate, and the kinetic energy (MuJoCo's own ``0.5 v' M v``).

    python bench/bench_impact_map.py [--steps 20] [--speed 0.3] [--after-ms 1] [--json]

Prints what it measured (per touchdown and RMS); no pass/fail.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import mujoco
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from gait.controller import WalkerController  # noqa: E402
from gait.impact import PlanarBiped  # noqa: E402
from gait.params import GaitParams, RobotParams, SwingParams  # noqa: E402
from sim_bridge.sim import WalkerSim  # noqa: E402
from trials.batch import START_PUSH_N, START_PUSH_S  # noqa: E402
from walker_config import load_yaml  # noqa: E402

SIDES = ("left", "right")


def kinetic_energy(sim: WalkerSim) -> float:
    M = np.zeros((sim.model.nv, sim.model.nv))
    mujoco.mj_fullM(sim.model, sim.data, M)
    v = sim.data.qvel
    return 0.5 * float(v @ M @ v)


def foot_contacts(sim: WalkerSim, foot_geoms: dict[int, int]) -> set[int]:
    """Legs (0 left, 1 right) whose foot touches the floor now."""
    out = set()
    for c in sim.data.contact[: sim.data.ncon]:
        for g in (int(c.geom1), int(c.geom2)):
            if g in foot_geoms:
                out.add(foot_geoms[g])
    return out


def state(sim: WalkerSim):
    """(u, phi, length, actuator) of gait.impact.PlanarBiped from the joint sensors."""
    s = sim.sensors()
    p, v = s.position, s.velocity
    u = np.array([v[j] for j in ("boom_x", "boom_z", "left_hip", "right_hip", "left_spring", "right_spring")])
    phi = (p["left_hip"], p["right_hip"])
    actuator = (p["left_leg"], p["right_leg"])
    length = tuple(0.485 + p[f"{side}_leg"] - p[f"{side}_spring"] for side in SIDES)
    return u, phi, length, actuator


def run(steps: int, speed: float, after_ms: float) -> dict:
    P = ROOT / "params"
    robot = load_yaml(RobotParams, P / "robot.yaml")
    gait = dataclasses.replace(load_yaml(GaitParams, P / "gait.yaml"), target_speed_mps=speed)
    swing = load_yaml(SwingParams, P / "swing.yaml")
    sim = WalkerSim(keyframe="ready")
    foot_geoms = {}  # every geom of each foot body -> leg
    for i, side in enumerate(SIDES):
        body = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, f"{side}_foot")
        first = int(sim.model.body_geomadr[body])
        foot_geoms.update({g: i for g in range(first, first + int(sim.model.body_geomnum[body]))})
    ctl = WalkerController(robot, gait, swing)
    sprung, rigid = PlanarBiped(springs=True), PlanarBiped(springs=False)
    sim.push(START_PUSH_N, START_PUSH_S)
    n_sub = round(0.001 / sim.dt_s)
    after_steps = max(1, round(after_ms * 1e-3 / sim.dt_s))
    rows, pending, touching, k = [], None, foot_contacts(sim, foot_geoms), 0
    watch = None  # (row, physics steps left) of the touchdown being followed
    while len(rows) < steps + 3 and sim.time_s < 60.0:
        if k % n_sub == 0:
            sample = sim.sensors()
            tick = ctl.update(sim.time_s, sample.position, sample.velocity)
            if pending is not None:
                sim.command(pending.position, pending.velocity, pending.effort)
            pending = tick.commands
        before = state(sim), kinetic_energy(sim)
        sim.step(1)
        k += 1
        now = foot_contacts(sim, foot_geoms)
        for leg in now - touching:  # touchdown of `leg`: predict from the speeds before this step
            (u, phi, length, actuator), ke = before
            pred = sprung.touchdown(leg, u, phi, length, actuator)
            pred_rigid = rigid.touchdown(leg, u, phi, length, actuator)
            rows.append({"t": round(sim.time_s, 4), "leg": SIDES[leg], "u_minus": u.tolist(), "ke_minus": ke,
                         "sprung": pred, "rigid": pred_rigid})
            watch = [rows[-1], after_steps]
        touching = now
        if watch is not None:
            watch[1] -= 1
            if watch[1] == 0:
                (u, *_), ke = state(sim), kinetic_energy(sim)
                watch[0].update(u_after=u.tolist(), ke_after=ke)
                watch = None
        if sim.sensors().position["boom_z"] < 0.35:
            break
    return summarize([r for r in rows[3:] if "u_after" in r][:steps], after_ms)


def summarize(rows: list[dict], after_ms: float) -> dict:
    out = {"after_ms": after_ms, "touchdowns": []}
    err = {"sprung": {"dx_h": [], "dz_h": [], "ds": [], "energy": []},
           "rigid": {"dx_h": [], "dz_h": [], "ds": [], "energy": []}}
    for r in rows:
        leg = 0 if r["leg"] == "left" else 1
        measured = np.array(r["u_after"])
        lost = r["ke_minus"] - r["ke_after"]
        row = {"t": r["t"], "leg": r["leg"], "measured": {"dx_h": measured[0], "dz_h": measured[1],
                                                           "ds": measured[4 + leg], "energy_lost_j": lost}}
        for name in ("sprung", "rigid"):
            p = r[name]
            pred = {"dx_h": p.u_plus[0], "dz_h": p.u_plus[1], "ds": p.u_plus[4 + leg],
                    "energy_lost_j": p.energy_lost_j, "impulse_n_s": p.impulse.tolist()}
            row[name] = pred
            err[name]["dx_h"].append(pred["dx_h"] - measured[0])
            err[name]["dz_h"].append(pred["dz_h"] - measured[1])
            err[name]["ds"].append(pred["ds"] - measured[4 + leg])
            err[name]["energy"].append(pred["energy_lost_j"] - lost)
        out["touchdowns"].append(row)
    out["rms_error"] = {name: {k: math.sqrt(float(np.mean(np.square(v)))) if v else None
                               for k, v in e.items()} for name, e in err.items()}
    touchdowns = out["touchdowns"]
    for name in ("measured", "sprung", "rigid"):
        out[f"mean_{name}_energy_lost_j"] = float(np.mean([t[name]["energy_lost_j"] for t in touchdowns]))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--speed", type=float, default=0.3)
    ap.add_argument("--after-ms", type=float, default=1.0, help="compare this long after the contact appears")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    out = run(args.steps, args.speed, args.after_ms)
    if args.json:
        json.dump(out, sys.stdout, indent=1, default=float)
        print()
        return 0
    print(f"{len(out['touchdowns'])} touchdowns at {args.speed} m/s; MuJoCo measured {args.after_ms} ms "
          f"after the contact appears")
    print(f"{'t s':>7s} {'leg':5s} | {'dx_h':>7s} {'dz_h':>7s} {'ds':>7s} {'lost J':>7s} | sprung model "
          f"{'dx_h':>7s} {'dz_h':>7s} {'ds':>7s} {'lost J':>7s} | rigid {'lost J':>7s}")
    for t in out["touchdowns"]:
        m, s, r = t["measured"], t["sprung"], t["rigid"]
        print(f"{t['t']:7.3f} {t['leg']:5s} | {m['dx_h']:7.3f} {m['dz_h']:7.3f} {m['ds']:7.3f} "
              f"{m['energy_lost_j']:7.4f} | {s['dx_h']:19.3f} {s['dz_h']:7.3f} {s['ds']:7.3f} "
              f"{s['energy_lost_j']:7.4f} | {r['energy_lost_j']:13.4f}")
    for name, e in out["rms_error"].items():
        print(f"RMS error, {name:6s} model: dx_h {e['dx_h']:.4f} m/s, dz_h {e['dz_h']:.4f} m/s, "
              f"spring rate {e['ds']:.4f} m/s, energy lost {e['energy']:.4f} J")
    print(f"mean energy lost: measured {out['mean_measured_energy_lost_j']:.4f} J, sprung model "
          f"{out['mean_sprung_energy_lost_j']:.4f} J, rigid model {out['mean_rigid_energy_lost_j']:.4f} J")
    return 0


if __name__ == "__main__":
    sys.exit(main())
