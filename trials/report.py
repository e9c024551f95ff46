"""``walker report BAG``: plots and a summary of a walking trial from its bag -- ours, or one recorded by
the real ``ros2 bag record`` -- without any of our nodes running.

Writes into ``--out`` (default ``<bag>_report``):

* ``speed_per_step.png`` -- midstance speed per step against the target (seed 1 Fig 6 / 8a);
* ``step_length_per_step.png`` -- each step's length against the commanded stride (``la_iv_m``, and the
  trial's ``--step-length`` schedule: seed 2's step-to-step control);
* ``energy.png`` -- the controlled energy (12) over time, coloured by phase, and its variation per swing
  phase (Fig 5);
* ``trajectories.png`` -- pendulum and swing-mass paths over the stance foot (Fig 8d);
* ``phases.png`` -- the phase timeline; ``kick.png`` -- kick rate and forced displacement;
* ``touchdown_losses.png`` -- the kinetic energy each touchdown took (seed 2 A.20);
* ``stop.png`` -- with ``--stop-at``: the torso speed around the stop, the last step and standing marked
  (seed 2 FPE); ``terrain.png`` -- on stairs: the ground and where the feet landed;
* ``latency.png`` -- sensor -> command latency at the recorder: the receive time of each command minus
  that of the ``/joint_states`` sample it answers;
* ``summary.md`` and ``summary.json`` -- the steps (the same records as ``walker trial --json``),
  mean/SD midstance speed per target segment, energy variation per phase, falls, contact events
  (slip, early lift-off, fall: gait.contact), pushes, latency p50/p99, gaps in the sample streams (and
  ``steps_across_gaps``: the steps computed across one, left out of the means), the
  touchdown losses, the gait modes planned (stop, standing, start, steps on stairs), the stop's and the
  start's figures, the energetics of the steady steps (cost of transport, mechanical and an electrical
  estimate with params/motors.yaml, from the ``/joint_states`` efforts: gait.energetics), and the topics
  that were missing. Bags of the older ``walker_state/1``,
  ``walker_phase/1`` and ``walker_plan/1`` schemas are read too (no force estimates, no contact
  events, no gait modes).

A bag without some topic still reports what it can and lists what is missing.
"""

from __future__ import annotations

import bisect
import contextlib
import dataclasses
import functools
import gc
import json
import math
import struct
from collections import defaultdict
from pathlib import Path

import numpy as np

from gait.energetics import EnergyMeter, Totals, load_motors
from gait.params import RobotParams
from gait.phase import Event, Phase
from gait.planner import GaitMode
from gait.steps import StopWatch, mean_sd, steady_speeds
from gait.terrain import Terrain
from msgs_py import labelled
from msgs_py.joints import JointSample, decode_joint_state, joint_state_from_cdr, stamp_from_cdr
from msgs_py.odom import OdomSample, odom_from_cdr
from msgs_py.records import CodecError, stamp_ns
from msgs_py.topics import (
    CMD_VEL,
    DIAGNOSTICS,
    ENERGY,
    ENERGY_PLANNER,
    JOINT_COMMANDS,
    JOINT_STATES,
    ODOM,
    PHASE,
    PLAN,
    STATE,
    TRIAL_INFO,
)
from msgs_py.typed import TOPICS, from_cdr, from_msg, message_class, type_name
from trials.bag import read_topics
from trials.matcher import StepMatcher
from walker_config import from_mapping, params_file

__all__ = ["energetics", "report", "summarize"]

ABORTED = "trial aborted: "  # the /diagnostics message of an aborted hardware trial (trials.trial)
NEEDED = {PHASE: "steps and phases", STATE: "steps and trajectories",
          ODOM: "midstance speeds", ENERGY: "energy and kick",
          JOINT_STATES: "sample gaps, energetics", JOINT_COMMANDS: "latency", DIAGNOSTICS: "falls",
          TRIAL_INFO: "trial metadata (robot, target, pushes)"}
#: a missing sample this many periods before a step's touchdown or after the next one still marks it
GAP_MARGIN_PERIODS = 5


#: the report's name of each record topic's series
_SERIES = {PHASE: "phase", STATE: "state", ENERGY: "energy", PLAN: "plan"}


def _record(topic: str, msg):
    """The record of a bag message on a record topic: a typed message (msgs_py.typed; its CDR bytes, read
    raw), or the labelled array of a bag recorded before them (msgs_py.labelled, any of its versions; a
    message rosbags deserialized names its type in ``__msgtype__``)."""
    cls = TOPICS[topic]
    if isinstance(msg, bytes):
        return from_cdr(cls, msg, topic)
    if getattr(msg, "__msgtype__", None) == labelled.TYPE:
        return labelled.decode(cls, msg, topic, older=True)
    return from_msg(cls, msg, topic)


def _stamp(m) -> int:
    """The header stamp (ns) of a JointState, read raw or deserialized."""
    if isinstance(m, bytes):
        try:
            sec, nanosec = stamp_from_cdr(m)
        except (ValueError, struct.error) as err:
            raise CodecError(JOINT_STATES, "header", f"no stamp: {err}") from err
        return stamp_ns(sec, nanosec)
    return stamp_ns(m.header.stamp.sec, m.header.stamp.nanosec)


def _odom(m) -> OdomSample:
    if isinstance(m, bytes):
        return odom_from_cdr(m, ODOM)
    p, v = m.pose.pose.position, m.twist.twist.linear
    return OdomSample(stamp_ns(m.header.stamp.sec, m.header.stamp.nanosec), (p.x, p.y, p.z), (v.x, v.y, v.z))


def _raw_types() -> set[str]:
    """The types the report reads from their CDR bytes (trials.bag.read_bag's ``raw_types``): the joint
    streams and odometry, and the walker records when walker_interfaces is here for their codec."""
    types = {"sensor_msgs/msg/JointState", "nav_msgs/msg/Odometry"}
    with contextlib.suppress(ImportError):
        types.update(type_name(cls) for cls in set(TOPICS.values()) if message_class(cls))
    return types


#: the topics the report reads; of the others (/clock: one per sample, as many as the joint states;
#: /walker/steps) it only says that they are there
READ = (*_SERIES, JOINT_STATES, JOINT_COMMANDS, ODOM, DIAGNOSTICS, CMD_VEL, TRIAL_INFO)


def _joint_state(msg) -> tuple[JointSample, int]:
    """A ``/joint_states`` message (read raw or deserialized) as its sample and its stamp (ns)."""
    sample = joint_state_from_cdr(msg) if isinstance(msg, bytes) else decode_joint_state(msg)
    return sample, stamp_ns(sample.stamp_sec, sample.stamp_nanosec)


def _decoder(topic: str):
    """``decode(msg)`` for a message of ``topic`` (CodecError if malformed); None for a topic the report
    does not decode."""
    if topic in _SERIES:
        return functools.partial(_record, topic)
    return {JOINT_STATES: _joint_state, JOINT_COMMANDS: _stamp, ODOM: _odom}.get(topic)


def _decode_all(streams: dict[str, list[tuple[int, object]]]):
    """Records per topic from trials.bag.read_topics' streams -- ``/joint_states`` and ``/joint_commands``
    as their stamps (ns), and the samples (``joint_samples``), ``/odom`` as msgs_py.odom.OdomSample --;
    malformed ones counted, by topic in the order of the first one's receive time (as a walk through the
    bag meets them)."""
    out = defaultdict(list)
    bad, first_bad = {}, {}
    for topic, messages in streams.items():
        if topic in (DIAGNOSTICS, CMD_VEL):
            out[topic] = messages  # as rosbags deserialized them
            continue
        decode = _decoder(topic)
        if decode is None:
            continue
        series = out[_SERIES.get(topic, topic)]
        for t, msg in messages:
            try:
                series.append((t, decode(msg)))
            except CodecError:
                bad[topic] = bad.get(topic, 0) + 1
                first_bad.setdefault(topic, t)
    if out.get(JOINT_STATES):
        samples = out.pop(JOINT_STATES)
        out["joint_samples"] = [sample for _, (sample, _) in samples]
        out[JOINT_STATES] = [(t, stamp) for t, (_, stamp) in samples]
    return out, dict(sorted(bad.items(), key=lambda kv: first_bad[kv[0]]))


def _cyclic_gc_paused(func):
    """``func`` with Python's cyclic garbage collector paused (and as it was after). Reading and decoding
    a bag makes some 10^5 objects that live on (records, samples, their tuples) and no reference cycles:
    each time they pass its threshold, the collector walks the whole heap again to find nothing -- six
    full collections in the report of a 20 s trial, 0.2 s, and more in the trial's own process, whose
    heap is bigger."""
    @functools.wraps(func)
    def paused(*args, **kwargs):
        enabled = gc.isenabled()
        gc.disable()
        try:
            return func(*args, **kwargs)
        finally:
            if enabled:
                gc.enable()

    return paused


@_cyclic_gc_paused
def summarize(bag: str | Path) -> tuple[dict, dict]:
    """The summary dict and the decoded series (for the plots)."""
    streams, info = read_topics(bag, READ, raw_types=_raw_types())
    rec, bad = _decode_all(streams)
    trial = info.get("trial") or {}
    target = trial.get("target_speed", math.nan)
    terrain = Terrain.parse(trial.get("terrain") or "flat")
    matcher = StepMatcher(target if target is not None else math.nan, keep=None,
                          until_s=trial.get("duration_s"), terrain=terrain)  # the span its monitor took
    schedule = sorted((float(t), float(v)) for t, v in trial.get("speed_schedule", []))
    for _, s in rec["state"]:
        matcher.state(s)
    for _, e in rec["energy"]:
        matcher.energy(e)
    for _, o in rec[ODOM]:
        matcher.odom(*divmod(o.stamp_ns, 1_000_000_000), o.velocity[0])
    for _, ph in rec["phase"]:
        t = ph.stamp_sec + ph.stamp_nanosec * 1e-9
        while schedule and schedule[0][0] <= t:
            matcher.target_speed = schedule.pop(0)[1]
        matcher.phase(ph)
    matcher.drain(final=True)
    steps = matcher.log.steps

    missing_s, period_s = _missing_samples(rec)
    across = _steps_across(steps, missing_s, GAP_MARGIN_PERIODS * period_s)

    segments = []
    def same(a, b) -> bool:
        return (a == b) or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))

    for s in steps:
        if not segments or not same(segments[-1]["target"], s.target_speed):
            segments.append({"target": s.target_speed, "steps": []})
        segments[-1]["steps"].append(s)
    seg_rows = []
    for seg in segments:
        # a step computed across a gap is not a figure of the walk: out of the means (still skipped first)
        steady = steady_speeds([dataclasses.replace(s, midstance_speed=math.nan) if s.index in across else s
                                for s in seg["steps"]])
        mean, sd = mean_sd(steady)
        seg_rows.append({"target": seg["target"], "steps": len(seg["steps"]), "steady_steps": len(steady),
                         "mean": mean, "sd": sd,
                         "error": None if mean is None or not math.isfinite(seg["target"] or math.nan)
                         else mean - seg["target"]})

    # energy variation within each swing phase of each step (max - min of the /walker/energy stream)
    variation = {p.name: [] for p in (Phase.SS_I, Phase.SS_II, Phase.SS_III)}
    phase_at = {(ph.stamp_sec, ph.stamp_nanosec): Phase(ph.phase) for _, ph in rec["phase"]}
    current, values = None, []
    for _, e in rec["energy"]:
        ph = phase_at.get((e.stamp_sec, e.stamp_nanosec))
        if ph is None:
            continue
        if ph != current:
            if current in (Phase.SS_I, Phase.SS_II, Phase.SS_III) and len(values) > 1:
                variation[current.name].append(max(values) - min(values))
            current, values = ph, []
        values.append(e.energy_j)
    energy_variation = {k: {"mean_J": mean_sd(v)[0], "max_J": max(v) if v else None, "phases": len(v)}
                        for k, v in variation.items()}

    # sample gaps: missing /joint_states samples (by stamp period), and states missing for samples
    gaps = {}
    js = sorted({stamp for _, stamp in rec[JOINT_STATES]})
    if len(js) > 2:
        d = np.diff(js)
        d = d[d > 0]
        period = _period_ns(js)
        missing = int(sum(round(x / period) - 1 for x in d if period and x > 1.5 * period))
        gaps["joint_states_period_s"] = period * 1e-9
        gaps["joint_states_missing"] = missing
        states = {s.stamp_ns for _, s in rec["state"]}
        if states:
            gaps["states_missing"] = len(set(js) - states)
    gaps["samples_missing"] = len(missing_s)
    # latency: sensor -> command as seen by the recorder (receive times of the command and of the sample
    # it answers), and the sim bridge's own figure (it measures every tick)
    age_ms = _command_ages_ms(rec)
    latency = {}
    if len(age_ms):
        latency = {"recorder_p50_ms": float(np.percentile(age_ms, 50)),
                   "recorder_p99_ms": float(np.percentile(age_ms, 99)), "commands": len(age_ms)}
    falls, bridge, abort, planner = [], {}, None, {}
    for _, d in rec[DIAGNOSTICS]:
        for st in d.status:
            level = st.level[0] if isinstance(st.level, (bytes, bytearray)) else int(st.level)
            if st.message.startswith(ABORTED) and abort is None:  # a hardware trial's monitor (trials.trial)
                abort = st.message[len(ABORTED):]
            if st.name.endswith(("sim_bridge", "hardware_bridge")):
                bridge = {kv.key: kv.value for kv in st.values}
            if st.name.endswith(ENERGY_PLANNER):
                planner = {kv.key: kv.value for kv in st.values}
            if level >= 2 and st.message not in [f["message"] for f in falls]:
                falls.append({"node": st.name, "message": st.message})
    if bridge:
        latency["bridge_latency_p50_periods"] = bridge.get("latency p50 periods")
        latency["bridge_latency_p99_periods"] = bridge.get("latency p99 periods")
        latency["bridge_lockstep_timeouts"] = bridge.get("lockstep timeouts")
    present = {t for t, n in info["message_counts"].items() if n}  # with messages, read or not
    robot = from_mapping(RobotParams, (trial.get("params") or {}).get("robot"), "the bag's trial info")
    summary = {
        "bag": str(bag), "recovered_from_truncated_bag": info["recovered"], "trial": trial,
        "topics": sorted(present),
        "missing_topics": {t: why for t, why in NEEDED.items() if t not in present},
        "malformed_messages": bad, "step_count": len(steps), "segments": seg_rows,
        "energy_variation_per_phase": energy_variation, "falls": falls, "aborted": abort,
        "contact_events": matcher.contact_events, "pushes": trial.get("pushes", []),
        "step_length_schedule": trial.get("step_length_schedule", []),
        "latency": latency, "gaps": gaps, "steps_across_gaps": sorted(across),
        "unmatched_phase_samples": matcher.unmatched,
        "terrain": trial.get("terrain") or "flat", "boom": trial.get("boom") or "slides",
        "gait_modes": _gait_modes(rec), "stop": _stop(rec, trial), "start": _start(steps, trial),
        "touchdown_losses": _touchdown_losses(rec, robot), "kick_adaptation": _adaptation(planner),
        "energetics": energetics(rec, steps, robot, missing_s),
        "steps": [s.as_dict() for s in steps],
    }
    return summary, rec


#: the actuated joints the energetics meter (DESIGN §2)
METERED = ("left_hip", "right_hip", "left_leg", "right_leg")


def energetics(rec: dict, steps, robot: RobotParams, missing_s=(), skip: int | None = None,
               motors=None) -> dict:
    """What the steady steps cost (gait.energetics), from the ``/joint_states`` efforts (``rec``, the
    decoded series of :func:`summarize`): over whole steps, from the touchdown of step ``skip`` (default
    STEADY_SKIP, the first in the means) to the last touchdown; ``{}`` when the bag has no efforts or too
    few steps. ``steps``: objects with ``t`` and ``index`` (gait.steps.Step). At the bag's 1 kHz the
    legs' work reads ~4 % below a meter at the physics step, and their peak force about half (the
    touchdown's spike and the leg servo's carriage mode are faster than 1 ms;
    ``walker compare`` meters every physics step).
    ``samples_missing``: samples lost inside the window (the meter bridges them: the figures are then
    estimates across the gap). ``motors``: gait.energetics.Motor by joint (default params/motors.yaml's)."""
    from gait.steps import STEADY_SKIP

    skip = STEADY_SKIP if skip is None else skip
    samples = rec.get("joint_samples") or []
    if len(steps) < skip + 2 or not any(j in s.effort for s in samples[:1] for j in METERED):
        return {}
    t0, t1 = steps[skip].t, steps[-1].t
    meter = EnergyMeter(METERED, load_motors(params_file("motors.yaml")) if motors is None else motors)
    start: Totals | None = None
    last_ns = None
    for s in sorted(samples, key=lambda x: (x.stamp_sec, x.stamp_nanosec)):
        ns = stamp_ns(s.stamp_sec, s.stamp_nanosec)
        if ns == last_ns:
            continue  # a repeated sample (lockstep): already metered
        last_ns = ns
        t = ns * 1e-9
        if t > t1 + 1e-9:
            break
        meter.sample(t, s.position, s.velocity, s.effort)
        if start is None and t >= t0 - 1e-9:  # the window starts at the touchdown's sample
            start = meter.totals()
            meter.reset_peaks()
    if start is None:
        return {}
    window = meter.totals().since(start)
    summary = window.summary(robot.total_mass_kg, robot.g_mps2)
    return {"from_step": steps[skip].index, "to_step": steps[-1].index, **summary,
            "samples_missing": sum(1 for t in missing_s if t0 <= t <= t1), "metered_from": JOINT_STATES}


#: the energy planner's /diagnostics keys of the kick adaptation (nodes/energy_planner.py, gait.adapt)
ADAPTATION_KEYS = {"learned energy offset [J]": "offset_j", "midstance speed error [m/s]": "last_error_mps",
                   "midstances learned from": "learned",
                   "midstances not learned (outside the window)": "skipped"}


def _adaptation(planner: dict[str, str]) -> dict:
    """The kick adaptation's state as the energy planner last reported it (docs/errata.md E17): ``{}`` if
    the bag has none."""
    out = {}
    for key, name in ADAPTATION_KEYS.items():
        if key in planner:
            with contextlib.suppress(ValueError):
                value = float(planner[key])
                out[name] = int(value) if name in ("learned", "skipped") else value
    return out


def _period_ns(stamps) -> float:
    """The sample period of sorted stamps (ns): the median step between two distinct ones; 0 without."""
    d = np.diff(np.asarray(stamps, dtype=np.int64))
    d = d[d > 0]
    return float(np.median(d)) if len(d) else 0.0


def _missing_samples(rec: dict) -> tuple[list[float], float]:
    """The sample times (s) missing from any of the streams the step figures come from (state, phase,
    odometry, energy), over the span they all cover, and the sample period (s): a sample the recording
    lost (a realtime recorder that fell behind) in one stream, or in all of them at once."""
    streams = [{o.stamp_ns for _, o in rec[ODOM]},
               *({r.stamp_ns for _, r in rec[key]} for key in ("state", "phase", "energy"))]
    streams = [st for st in streams if len(st) > 2]
    if not streams:
        return [], 0.0
    period = int(_period_ns(sorted(set().union(*streams))))
    if period <= 0:
        return [], 0.0
    first, last = max(min(st) for st in streams), min(max(st) for st in streams)
    grid = first + period * np.arange((last - first) // period + 1, dtype=np.int64)
    present = np.array(sorted(set.intersection(*streams)), dtype=np.int64)
    # a stamp counts as present within a tenth of a period (the grid of a wall-clock bridge jitters)
    at = np.clip(np.searchsorted(present, grid), 1, max(len(present) - 1, 1))
    near = np.minimum(np.abs(present[at] - grid), np.abs(present[at - 1] - grid)) if len(present) > 1 \
        else np.full(len(grid), period)
    missing = grid[near > period // 10]
    return [float(t) * 1e-9 for t in missing], period * 1e-9


def _steps_across(steps, missing_s: list[float], margin_s: float) -> set[int]:
    """The indices of the steps with a missing sample from ``margin_s`` before their touchdown to
    ``margin_s`` after the next one (their figures -- touchdown, midstance, length -- came across it)."""
    if not missing_s:
        return set()
    out = set()
    for k, step in enumerate(steps):
        end = steps[k + 1].t if k + 1 < len(steps) else math.inf
        lo = bisect.bisect_left(missing_s, step.t - margin_s)
        if lo < len(missing_s) and missing_s[lo] <= end + margin_s:
            out.add(step.index)
    return out


def _gait_modes(rec: dict) -> list[dict]:
    """Every plan that was not a walking step (seed 2: the stop's last step, standing, the start), and the
    walking plans of a changed stride or on stairs: ``{"t", "mode", "stride_m", "rise_m"}``."""
    out = []
    for _, p in rec["plan"]:
        if p.mode != GaitMode.WALK or p.rise_m:
            out.append({"t": round(p.stamp_s, 4), "mode": GaitMode(p.mode).name.lower(),
                        "stride_m": round(p.stride_m, 4), "rise_m": round(p.rise_m, 4)})
    return out


def _stop(rec: dict, trial: dict) -> dict:
    """A stop's figures (gait.steps.StopWatch, as the trial's monitor keeps them), from the plans,
    the phase events and the torso speed in the bag; ``{}`` without a stop request."""
    if trial.get("stop_at") is None:
        return {}
    watch = StopWatch()
    watch.request(float(trial["stop_at"]))
    odom = [(o.stamp_ns * 1e-9, "odom", o) for _, o in rec[ODOM]]
    events = sorted([(p.stamp_s, "phase", p) for _, p in rec["phase"]]
                    + [(p.stamp_s, "plan", p) for _, p in rec["plan"]] + odom, key=lambda e: e[0])
    plan, vx = None, math.nan
    for t, kind, m in events:
        if kind == "plan":
            plan = m
        elif kind == "odom":
            vx = m.velocity[0]
        elif t >= watch.request_s:
            watch.sample(t, plan, Event(m.event), vx)
    out = watch.summary()
    out["final_speed"] = None if math.isnan(vx) else round(vx, 5)
    out["standing"] = plan is not None and plan.mode == GaitMode.STAND
    return out


def _start(steps, trial: dict) -> dict:
    """From standing: each step's midstance speed until the first within 0.03 m/s of the target."""
    if trial.get("start") != "standing":
        return {}
    target = trial.get("target_speed")
    speeds = [s.midstance_speed for s in steps if math.isfinite(s.midstance_speed)]
    near = next((i for i, v in enumerate(speeds) if target is not None and abs(v - target) <= 0.03), None)
    return {"first_speeds": [round(v, 4) for v in speeds[:8]], "steps_to_target": near}


def _touchdown_losses(rec: dict, robot: RobotParams, window_s: float = 0.01) -> list[dict]:
    """Kinetic energy of the model's two masses (``1/2 m_p |dp_p|^2 + 1/2 m_a |dp_a|^2``, /walker/state)
    just before each touchdown and ``window_s`` after it: what the landing took (seed 2 A.20 predicts
    it from the impact; bench/bench_impact_map.py compares the two on the MuJoCo robot)."""
    states = sorted(((s.stamp_s, s) for _, s in rec["state"]), key=lambda x: x[0])
    if not states:
        return []
    times = [t for t, _ in states]

    def kinetic(s) -> float:
        return 0.5 * robot.m_p_kg * (s.dx_p_mps**2 + s.dz_p_mps**2) + 0.5 * robot.m_a_kg * (
            s.dx_a_mps**2 + s.dz_a_mps**2)

    out = []
    for _, ph in rec["phase"]:
        if ph.event != Event.TOUCHDOWN:
            continue
        i = bisect.bisect_left(times, ph.stamp_s)
        j = bisect.bisect_left(times, ph.stamp_s + window_s)
        if i > 0 and j < len(states):
            before, after = kinetic(states[i - 1][1]), kinetic(states[j][1])
            out.append({"t": round(ph.stamp_s, 4), "step": ph.step_index, "before_j": round(before, 4),
                        "after_j": round(after, 4), "lost_j": round(before - after, 4)})
    return out


def _command_ages_ms(rec: dict) -> np.ndarray:
    """Receive time of each command minus the receive time of the first ``/joint_states`` sample it
    answers (same stamp), in ms, in the commands' order: the sensor -> command latency at the recorder's
    clock."""
    if not rec[JOINT_STATES] or not rec[JOINT_COMMANDS]:
        return np.zeros(0)
    sample_t, sample_stamp = np.array(rec[JOINT_STATES], dtype=np.int64).T
    stamps, first = np.unique(sample_stamp, return_index=True)
    t, stamp = np.array(rec[JOINT_COMMANDS], dtype=np.int64).T
    at = np.minimum(np.searchsorted(stamps, stamp), len(stamps) - 1)
    answered = stamps[at] == stamp
    return (t[answered] - sample_t[first[at[answered]]]) * 1e-6


def _markdown(s: dict) -> str:
    def num(x, f="{:.4f}"):
        return "-" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f.format(x)

    lines = [f"# Walking trial report: `{s['bag']}`", ""]
    t = s["trial"]
    if t:
        lines += [f"robot **{t.get('robot', '?')}**, target {t.get('target_speed', '?')} m/s, "
                  f"duration {t.get('duration_s', '?')} s, mode {t.get('mode', '?')}, "
                  f"git {t.get('git_revision', '?')}, started {t.get('start_time', '?')}", ""]
    if s["recovered_from_truncated_bag"]:
        lines += ["*Recovered from a bag without metadata (the recorder was killed).*", ""]
    if s.get("aborted"):
        lines += [f"**Aborted: {s['aborted']}** (damping, then the motors disabled)", ""]
    lines += [f"{s['step_count']} steps; falls: {len(s['falls'])}; pushes: {len(s['pushes'])}", "",
              "| target m/s | steps | steady | mean m/s | SD m/s | error m/s |", "|---|---|---|---|---|---|"]
    for r in s["segments"]:
        lines.append(f"| {num(r['target'], '{:.3f}')} | {r['steps']} | {r['steady_steps']} "
                     f"| {num(r['mean'])} | {num(r['sd'])} | {num(r['error'])} |")
    lines += ["", "| phase | mean energy variation J | max J | phases |", "|---|---|---|---|"]
    for k, v in s["energy_variation_per_phase"].items():
        lines.append(f"| {k} | {num(v['mean_J'])} | {num(v['max_J'])} | {v['phases']} |")
    lines += ["", f"latency: {json.dumps(s['latency'])}", f"gaps: {json.dumps(s['gaps'])}"]
    if s["steps_across_gaps"]:
        lines += ["", "steps computed across a sample gap (the recording lost samples), left out of the "
                  "means: " + ", ".join(map(str, s["steps_across_gaps"]))]
    for f in s["falls"]:
        lines.append(f"- fall / error: {f['node']}: {f['message']}")
    if s["contact_events"]:
        kinds = defaultdict(int)
        for e in s["contact_events"]:
            kinds[f"{e['kind']} {e['leg']}"] += 1
        first = s["contact_events"][0]
        lines += ["", f"contact events (seed 2 A.9/A.10): {len(s['contact_events'])} ("
                  + ", ".join(f"{k}: {n}" for k, n in sorted(kinds.items()))
                  + f"); first: {first['kind']} {first['leg']} at {first['t']:.3f} s"]
    if s["touchdown_losses"]:
        lost = [x["lost_j"] for x in s["touchdown_losses"]]
        mean, sd = mean_sd(lost)
        lines += ["", f"touchdown (seed 2 A.20): the model's kinetic energy drops by {num(mean)} J on "
                  f"average over the 10 ms after touchdown (SD {num(sd)}, {len(lost)} touchdowns)"]
    if s["stop"]:
        st = s["stop"]
        lines += ["", f"stop (seed 2 FPE) requested at {st['requested_at']} s: last step planned "
                  f"{num(st['stride_m'], '{:.3f}')} m, {st['touchdowns']} touchdown(s) to standing "
                  f"(standing {st['standing']}, after {st['standing_after_s']} s), at rest (< 0.02 m/s) "
                  f"after {st['at_rest_after_s']} s, final torso speed {num(st['final_speed'])} m/s"]
    if s.get("kick_adaptation"):
        a = s["kick_adaptation"]
        lines += ["", f"kick adaptation (errata E17): offset {num(a.get('offset_j'))} J learned from "
                  f"{a.get('learned', '-')} midstances ({a.get('skipped', '-')} outside its window), last "
                  f"midstance error {num(a.get('last_error_mps'))} m/s"]
    if s.get("energetics"):
        e = s["energetics"]
        peaks = {j: d["peak_effort"] for j, d in e["joints"].items()}
        hip, leg = max(peaks["left_hip"], peaks["right_hip"]), max(peaks["left_leg"], peaks["right_leg"])
        lines += ["", f"energetics (steps {e['from_step']}-{e['to_step']}, "
                  f"{num(e['distance_m'], '{:.2f}')} m in {num(e['duration_s'], '{:.2f}')} s): "
                  f"cost of transport {num(e['cot_mechanical'])} mechanical (sum |effort * velocity| "
                  f"/ m g d), {num(e['cot_electrical'])} electrical (with params/motors.yaml's copper "
                  f"losses); peak hip torque {num(hip, '{:.1f}')} N*m, peak leg force "
                  f"{num(leg, '{:.0f}')} N; "
                  "metered from the bag's /joint_states (at 1 kHz the legs' work reads ~4 % low: "
                  "`walker compare` meters every physics step)"
                  + (f"; {e['samples_missing']} samples missing in the window"
                     if e["samples_missing"] else "")]
    if s["start"]:
        lines += ["", f"start from standing: midstance speeds {s['start']['first_speeds']}, first within "
                  f"0.03 m/s of the target at step {s['start']['steps_to_target']}"]
    if s.get("boom", "slides") != "slides":
        lines += ["", f"boom: {s['boom']} (sim_bridge.boom: the robot on a lab boom's arm, walking on a "
                  "circle; x is the arc length at the hip's radius)"]
    if s["terrain"] != "flat":
        on = [x for x in s["gait_modes"] if x["rise_m"]]
        lines += ["", f"terrain {s['terrain']}: {sum(x['rise_m'] > 0 for x in on)} steps up, "
                  f"{sum(x['rise_m'] < 0 for x in on)} down (`terrain.png`)"]
    v = s.get("video")
    if v and "error" in v:
        lines += ["", f"video: not made: {v['error']}"]
    elif v:
        lines += ["", f"video: [video.mp4](video.mp4) ({v['frames']} frames at {v['fps']} fps, "
                  f"{v['width']}x{v['height']}), poster: ![poster](poster.png)"]
    if s["missing_topics"]:
        lines += ["", "Missing topics (what could not be reported):"]
        lines += [f"- `{t}`: {why}" for t, why in s["missing_topics"].items()]
    return "\n".join(lines) + "\n"


#: the plots' resolution (dots per inch of the PNGs)
DPI = 110


def _cells(fig) -> tuple[int, int]:
    """Twice the figure's size in pixels at :data:`DPI` (across, up): more than twice what any of its axes
    spans (:func:`_thin`)."""
    w, h = fig.get_size_inches() * DPI
    return 2 * int(w), 2 * int(h)


def _thin(x: np.ndarray, y: np.ndarray, cells: tuple[int, int]) -> np.ndarray:
    """The indices of the points of a line or marker plot to draw, in order: of each run of consecutive
    points within one of ``cells`` (across, up) equal cells over the points' extent, the first and the
    last (and every point that is not finite). With twice the figure's pixels a cell is at most half a
    pixel: the line through the points kept crosses the same pixels as the line through all, their
    markers cover the same pixels but for antialiasing -- and the points matplotlib counts to put a legend
    at its "best" place (where it covers the fewest) stay as many where the line moves (each sample of a
    kick's spike), fewer only where it dwells."""
    finite = np.isfinite(x) & np.isfinite(y)
    if len(x) < 3 or not finite.any():
        return np.arange(len(x))
    cell = np.zeros(len(x), dtype=np.int64)
    for v, n in zip((x, y), cells, strict=True):
        lo, hi = v[finite].min(), v[finite].max()
        scaled = np.where(finite, (v - lo) * (n / ((hi - lo) or 1.0)), 0.0)
        cell = cell * (n + 1) + np.clip(scaled, 0, n).astype(np.int64)
    change = cell[1:] != cell[:-1]
    return np.flatnonzero(np.r_[True, change] | np.r_[change, True] | ~finite)


def _thin_steps(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A ``steps-post`` line as the same steps: only its changes of value, and its last point."""
    keep = np.flatnonzero(np.r_[True, y[1:] != y[:-1]])
    if len(x) and keep[-1] != len(x) - 1:
        keep = np.r_[keep, len(x) - 1]
    return x[keep], y[keep]


def _plots(summary: dict, rec: dict, out: Path) -> list[Path]:
    """The PNGs. The streams of one point per sample (20 k in a 20 s trial) are drawn thinned to the
    pixels they span (:func:`_thin`, :func:`_thin_steps`): the same figure, without matplotlib's work
    per point (drawing it, transforming it, counting it to place a legend) on some 30 points a pixel."""
    from matplotlib.figure import Figure  # pyplot's figure registry not needed: Agg for the PNGs

    written = []

    def subplots(*grid, figsize, **kwargs):
        fig = Figure(figsize=figsize)
        return fig, fig.subplots(*grid, **kwargs)

    def save(fig, name):
        path = out / name
        fig.tight_layout()
        # tight_layout leaves a placeholder layout engine behind, for which savefig first draws the whole
        # figure once more (without rendering it) before drawing it for the PNG: the same pixels, twice
        # the work (each legend's "best" place searched again over all its points)
        fig.set_layout_engine(None)
        fig.savefig(path, dpi=DPI)
        written.append(path)

    steps = [s for s in summary["steps"] if s["midstance_speed"] is not None]
    if steps:
        fig, ax = subplots(figsize=(7, 3.5))
        ax.plot([s["index"] for s in steps], [s["midstance_speed"] for s in steps], "o-", label="midstance")
        ax.step([s["index"] for s in steps], [s["target_speed"] for s in steps], "k--", where="mid",
                label="target")
        gapped = [s for s in steps if s["index"] in set(summary["steps_across_gaps"])]
        if gapped:
            ax.plot([s["index"] for s in gapped], [s["midstance_speed"] for s in gapped], "x", color="red",
                    markersize=10, label="across a sample gap (not in the means)")
        ax.set(xlabel="step", ylabel="speed [m/s]", title="Midstance speed per step (seed 1 Fig 8a)")
        ax.legend()
        save(fig, "speed_per_step.png")
    lengths = [s for s in summary["steps"] if s["step_length"] is not None]
    if lengths:
        fig, ax = subplots(figsize=(7, 3.0))
        ax.plot([s["index"] for s in lengths], [s["step_length"] for s in lengths], "o-", label="step length")
        nominal = ((summary["trial"].get("params") or {}).get("gait") or {}).get("la_iv_m")
        if nominal is not None:
            schedule = sorted(summary["step_length_schedule"])
            commanded = [next((v for t, v in reversed(schedule) if t <= s["t"]), nominal) for s in lengths]
            ax.step([s["index"] for s in lengths], commanded, "k--", where="mid", label="command")
        ax.set(xlabel="step", ylabel="stride [m]", title="Step length per step (seed 2 eq 1: step-to-step)")
        ax.legend()
        save(fig, "step_length_per_step.png")
    phase_at = {(ph.stamp_sec, ph.stamp_nanosec): ph.phase for _, ph in rec["phase"]}
    if rec["energy"]:
        t = np.array([e.stamp_sec + e.stamp_nanosec * 1e-9 for _, e in rec["energy"]])
        e, target, kick_rate, kick_l = np.array([(x.energy_j, x.target_energy_j, x.kick_rate_mps,
                                                  x.kick_displacement_m) for _, x in rec["energy"]]).T
        ph = np.array([phase_at.get((x.stamp_sec, x.stamp_nanosec), -1) for _, x in rec["energy"]])
        fig, (a1, a2) = subplots(2, 1, figsize=(8, 5), sharex=True)
        cells = _cells(fig)
        for p, c in zip(range(4), ("tab:gray", "tab:blue", "tab:orange", "tab:green"), strict=True):
            tp, ep = t[ph == p], e[ph == p]
            k = _thin(tp, ep, cells)
            a1.plot(tp[k], ep[k], ".", ms=1.5, color=c, label=Phase(p).name)
        k = _thin(t, target, cells)
        a1.plot(t[k], target[k], "k--", lw=0.8, label="target")
        a1.set(ylabel="E (12) [J]", title="Controlled energy by phase (seed 1 Fig 5)")
        a1.legend(markerscale=6, fontsize=7)
        for y, label in ((kick_rate, "kick rate [m/s]"), (10 * kick_l, "10 x l_f [m]")):
            k = _thin(t, y, cells)
            a2.plot(t[k], y[k], lw=0.8, label=label)
        a2.set(xlabel="t [s]", title="Kick command")
        a2.legend(fontsize=7)
        save(fig, "energy.png")
    if rec["state"]:
        fig, ax = subplots(figsize=(5, 4))
        states = [s for _, s in rec["state"]]
        in_ss = np.array([phase_at.get((s.stamp_sec, s.stamp_nanosec), 0) for s in states]) != 0
        if in_ss.any():
            xp, zp, xa, za = np.array([(s.x_p_m, s.z_p_m, s.x_a_m, s.z_a_m) for s in states])[in_ss].T
            cells = _cells(fig)
            kp, ka = _thin(xp, zp, cells), _thin(xa, za, cells)
            ax.plot(xp[kp], zp[kp], ".", ms=1, label="pendulum p_p")
            ax.plot(xa[ka], za[ka], ".", ms=1, label="swing mass p_a")
        ax.set(xlabel="x over the stance foot [m]", ylabel="z [m]", title="SS trajectories (seed 1 Fig 8d)",
               aspect="equal")
        ax.legend(markerscale=8, fontsize=7)
        save(fig, "trajectories.png")
    if rec["phase"]:
        fig, ax = subplots(figsize=(8, 2.2))
        # not snapped to the pixel grid, as the unthinned line was not (matplotlib snaps a path of
        # horizontal and vertical segments only when it has fewer than 1024 points)
        ax.plot(*_thin_steps(np.array([p.stamp_sec + p.stamp_nanosec * 1e-9 for _, p in rec["phase"]]),
                             np.array([p.phase for _, p in rec["phase"]])), drawstyle="steps-post", lw=0.8,
                snap=False)
        ax.set(xlabel="t [s]", yticks=range(4), yticklabels=[p.name for p in Phase], title="Phases")
        save(fig, "phases.png")
    if summary["touchdown_losses"]:
        losses = summary["touchdown_losses"]
        fig, ax = subplots(figsize=(7, 3.0))
        ax.plot([x["step"] for x in losses], [x["lost_j"] for x in losses], "o-")
        ax.set(xlabel="step", ylabel="kinetic energy lost [J]",
               title="Touchdown: kinetic energy lost in the 10 ms after (seed 2 A.20)")
        save(fig, "touchdown_losses.png")
    if summary["terrain"] != "flat" and summary["steps"]:
        terrain = Terrain.parse(summary["terrain"])
        xs = np.linspace(0.0, max(s["stance_foot_x"] for s in summary["steps"]) + 0.5, 800)
        fig, ax = subplots(figsize=(8, 2.6))
        ax.plot(xs, [terrain.height(x) for x in xs], "k-", drawstyle="steps-post", label="ground")
        ax.plot([s["stance_foot_x"] for s in summary["steps"]],
                [s["terrain_height"] for s in summary["steps"]], "o", label="footholds")
        ax.set(xlabel="x [m]", ylabel="z [m]", title=f"Stairs ({summary['terrain']}): where the feet landed")
        ax.legend()
        save(fig, "terrain.png")
    if summary["stop"] and rec[ODOM]:
        t = np.array([o.stamp_ns * 1e-9 for _, o in rec[ODOM]])
        v = np.array([o.velocity[0] for _, o in rec[ODOM]])
        at = summary["stop"]["requested_at"]
        keep = t >= at - 2.0
        fig, ax = subplots(figsize=(7, 3.0))
        t, v = t[keep], v[keep]
        k = _thin(t, v, _cells(fig))
        ax.plot(t[k], v[k], lw=0.8)
        ax.axvline(at, color="k", ls="--", label="stop requested")
        for x in summary["gait_modes"]:
            if x["mode"] in ("last_step", "stand") and x["t"] >= at:
                ax.axvline(x["t"], color="r" if x["mode"] == "stand" else "g", ls=":", label=x["mode"])
        ax.axhspan(-0.02, 0.02, color="0.9")
        ax.set(xlabel="t [s]", ylabel="torso speed [m/s]",
               title="Stop by foot-placement estimation (seed 2 B.10)")
        ax.legend(fontsize=7)
        save(fig, "stop.png")
    age = _command_ages_ms(rec)
    if len(age):
        fig, ax = subplots(figsize=(5, 3))
        ax.hist(age, bins=50)
        ax.set(xlabel="command receive time - its sample's [ms]", ylabel="commands",
               title="Sensor -> command latency (at the recorder)")
        save(fig, "latency.png")
    return written


@_cyclic_gc_paused  # through the plots too: the records would be walked again in their collections
def report(bag: str | Path, out: str | Path | None = None, video: bool = False) -> tuple[dict, list[Path]]:
    """Write the plots and summaries (and with ``video`` the trial's ``video.mp4`` and ``poster.png``,
    trials.video, linked from ``summary.md``; a video that cannot be made is ``summary["video"]["error"]``,
    the rest is written all the same); returns the summary and the files written."""
    bag = Path(bag)
    out = Path(out) if out else bag.with_name(bag.name + "_report")
    out.mkdir(parents=True, exist_ok=True)
    summary, rec = summarize(bag)
    files = _plots(summary, rec, out)
    if video:
        from trials.video import VideoError, video_from_bag

        try:
            summary["video"] = video_from_bag(bag, out, summary["terrain"])
            files += [Path(summary["video"]["video"]), Path(summary["video"]["poster"])]
        except VideoError as err:
            summary["video"] = {"error": str(err)}
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out / "summary.md").write_text(_markdown(summary))
    return summary, [*files, out / "summary.json", out / "summary.md"]
