"""The per-sample logic of the controller nodes, ROS-free, so the node graph and the batch runner
(``walker sweep``) run the very same code.

* :class:`KickCore` -- the ``kick_controller``: the energy of (12) + (A5) against the plan's target (14),
  the kick law (15) on the rear leg in double support, zero input in single support.
* :class:`SwingCore` -- the ``swing_generator``: the swing leg on the constraint (10) by hip torque (a PD
  on the inverse kinematics of (10), plus gravity) and a leg-length position target; the stance hip
  cancels the swing hip's reaction on the torso.
* :class:`GaitSequencer` -- the ``energy_planner``'s "when" and "what": a plan at start-up in double
  support and at every touchdown (event iv); on a stop request the next one is the stop step (seed 2
  FPE), whose touchdown plans standing; on a start request while standing, the first step.
* :class:`WalkerController` -- all of it in one object for the batch runner: estimator -> phase ->
  planner -> kick + swing, one call per sample, and the contact monitor (gait.contact) of the
  ``phase_detector``.

Joint commands are :class:`Commands` by joint name (DESIGN §2): hips take an effort (N*m); legs a
position target (the forced displacement ``l_f`` of the spring base, m) and/or a velocity (m/s).

The records made at every sample -- :class:`Commands`, :class:`KickOutput`, :class:`SwingOutput`,
:class:`Tick`, and gait.estimator.ModelState, gait.contact's LegContact and ContactReport,
sim_bridge.sim.SimSample -- are plain dataclasses, not frozen: a batch trial makes about ten of them a
sample, and CPython 3.11's frozen ``__init__`` (an ``object.__setattr__`` per field) costs several times
a plain one's. They are read-only by convention.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .adapt import EnergyAdapter
from .contact import ContactMonitor, ContactReport, by_leg
from .energy import catch_up_velocity_scalar, conserved_energy_scalar
from .estimator import ModelState, StateEstimator
from .kick import KickGains, KickLaw
from .kinematics import stance_leg_from_pendulum, stance_leg_length, swing_leg_ik, swing_leg_ik_velocity
from .params import ContactParams, EstimatorParams, GaitParams, RobotParams, SwingParams
from .phase import DS, LIFT_OFF, MIDSTANCE, SS_I, TOUCHDOWN, Event, Phase, PhaseTracker
from .planar import Vec2, clip_scalar, hypot_scalar
from .planner import STAND, START, GaitMode, StepPlan, StepPlanner, midstance_target_energy
from .swing import joint_targets

__all__ = ["Commands", "GaitSequencer", "KickCore", "KickOutput", "SwingCore", "SwingOutput",
           "WalkerController", "merge"]


@dataclass  # not frozen: made every sample (the module docstring)
class Commands:
    """Joint commands by joint name; a joint missing from a column is not commanded."""

    position: dict[str, float] = field(default_factory=dict)
    velocity: dict[str, float] = field(default_factory=dict)
    effort: dict[str, float] = field(default_factory=dict)


def merge(*commands: Commands | None) -> Commands:
    """One command from several (later ones win per joint and column)."""
    position: dict[str, float] = {}
    velocity: dict[str, float] = {}
    effort: dict[str, float] = {}
    for c in commands:
        if c is not None:
            position.update(c.position)
            velocity.update(c.velocity)
            effort.update(c.effort)
    return Commands(position, velocity, effort)


def _sides(stance_left: bool) -> tuple[str, str]:
    return ("left", "right") if stance_left else ("right", "left")


class _Joints(NamedTuple):
    """The joint names of one stance side: the stance leg's, the other (swing, or in DS rear) leg's."""

    stance_leg: str
    other_leg: str
    stance_hip: str
    other_hip: str


_JOINTS = {stance_left: _Joints(*(f"{side}_{joint}" for joint in ("leg", "hip")
                                   for side in _sides(stance_left)))
           for stance_left in (True, False)}  # by ModelState.stance_left


# --------------------------------------------------------------------------------------------- kick
@dataclass  # not frozen: made every sample (the module docstring)
class KickOutput:
    commands: Commands
    energy_j: float
    energy_error_j: float
    rate_mps: float
    displacement_m: float


def support_energy(robot: RobotParams, s: ModelState, plan: StepPlan, dp_p: Vec2 | None = None) -> float:
    """(12) with phase I's constraint plus the stance spring (A5) and the leg servo in series (E16), at the
    pendulum velocity ``dp_p`` (default: the state's), on floats (``conserved_energy_scalar``)."""
    C, B = plan.constraints[0]
    dp = s.dp_p.tolist() if dp_p is None else dp_p
    e = conserved_energy_scalar(s.p_p.tolist(), dp, C, B, robot.m_p_kg, robot.m_a_kg, robot.g_mps2)
    return e + robot.leg_spring_energy(s.stance_spring)


class KickCore:
    """Seed 1 (14)-(15): in DS the rear leg's forced displacement rate from the energy error; the stance
    leg's base held at ``l_f = 0``."""

    def __init__(self, robot: RobotParams, gait: GaitParams):
        self.robot = robot
        self.law = KickLaw(KickGains.from_gait(gait))
        self.catch_up = gait.liftoff_catch_up
        self.kick_from_step = gait.kick_from_step
        self.start_rate = gait.start_lean_rate_radps

    def configure(self, gait: GaitParams) -> None:
        """Live gains; the law keeps its state."""
        self.law.gains = KickGains.from_gait(gait)
        self.catch_up = gait.liftoff_catch_up
        self.kick_from_step = gait.kick_from_step
        self.start_rate = gait.start_lean_rate_radps

    def reset(self) -> None:
        """At touchdown and lift-off: a new double support starts from ``l_f = 0``."""
        self.law.reset()

    @staticmethod
    def stance_leg(plan: StepPlan, s: ModelState) -> tuple[float, float]:
        """The stance leg's ``(l_f, dl_f/dt)`` now: on stairs (seed 2 §4) the plan's transition at the
        present lean (StepPlan.stance_transition: from lift-off to midstance; errata E21), its rate from
        the lean's; the start value in double support, where the lean is behind the lift-off lean. Both
        are 0 on the flat."""
        if not plan.stairs:
            return plan.stance_lf_end_m, 0.0
        (px, pz), (dx, dz) = s.p_p.tolist(), s.dp_p.tolist()
        lf, slope = plan.stance_transition(math.atan2(px, pz))[:2]
        return lf, slope * (pz * dx - px * dz) / (px * px + pz * pz)  # d lean / dt of p = r (sin, cos)

    def _start(self, s: ModelState, energy: float, e_err: float, in_ds: bool) -> KickOutput:
        """The first push from standing (a START plan's double support): the rear leg lengthens so that the
        hip turns forward about the front foot at ``start_lean_rate_radps``, the front leg's length held --
        the hip neither rises (the front foot would unload: a hop) nor sinks. At lift-off the pendulum is
        near upright over the front foot, moving forward: it falls forward into the first step, as seed 2
        §3 starts from standing; the kicks of the next double supports bring the speed up."""
        stance, rear = _sides(s.stance_left)
        cmd = Commands(position={f"{stance}_leg": 0.0}, velocity={f"{stance}_leg": 0.0})
        rate = 0.0
        if in_ds:
            _, length = stance_leg_from_pendulum(self.robot, s.p_p)
            hip = s.p_p * float(length / np.hypot(*s.p_p))  # relative to the front foot
            to_hip = hip - np.array([s.rear_foot_x - s.stance_foot_x, 0.0])
            d_hip = self.start_rate * np.array([hip[1], -hip[0]])  # d/dt of L (sin th, cos th)
            rate = float(to_hip @ d_hip / np.hypot(*to_hip))
            cmd.velocity[f"{rear}_leg"] = rate
        return KickOutput(cmd, energy, e_err, rate, float(self.law.lf[0]))

    def energy(self, s: ModelState, plan: StepPlan) -> float:
        """:func:`support_energy`; in double support the rear leg still stands: with ``liftoff_catch_up``
        the pendulum velocity is the one left once the lifted leg has caught up with (10)
        (gait.energy.catch_up_velocity, errata E14) -- the energy single support will conserve, not the
        literal one. (On floats: the scalar twin ``catch_up_velocity_scalar``.)"""
        dp = None
        if self.catch_up and s.double_support:
            r = self.robot
            dp = catch_up_velocity_scalar(s.p_p.tolist(), s.dp_p.tolist(), s.p_a.tolist(), s.dp_a.tolist(),
                                          plan.constraints[0][0], r.m_p_kg, r.m_a_kg)
        return support_energy(self.robot, s, plan, dp)

    def update(self, s: ModelState, plan: StepPlan, phase: Phase, dt_s: float, step_index: int = 1
               ) -> KickOutput:
        """One sample ``dt_s`` after the last (0: a repeated sample). In DS the rear leg kicks (from step
        ``kick_from_step`` on: the double support of the start belongs to the start push -- unless the
        plan is a start from standing); in SS the stance leg holds. Standing (a STAND plan) both spring
        bases hold ``l_f = 0`` (on stairs: the front leg short by the last step's rise, or the rear leg by
        its drop, as they landed)."""
        energy = self.energy(s, plan)
        e_err = plan.target_energy_j - energy
        mode = plan.mode
        if mode == STAND:  # on stairs the legs keep the lengths they stand at (seed 2 §4)
            names = _JOINTS[s.stance_left]
            legs = {names.stance_leg: -max(plan.rise_m, 0.0), names.other_leg: -max(-plan.rise_m, 0.0)}
            hold = Commands(position=legs, velocity=dict.fromkeys(legs, 0.0))
            return KickOutput(hold, energy, 0.0, 0.0, 0.0)
        if mode == START:
            return self._start(s, energy, e_err, phase == DS)
        in_ds = phase == DS and step_index >= self.kick_from_step
        # a repeated sample (dt 0: the sim bridge waiting for the graph) gets the hold, the law is not run
        rate = self.law.step_scalar(e_err, dt_s, in_ds) if dt_s > 0 else 0.0
        # The stance (in DS: the front) leg's spring base sits at l_f = 0, the natural length l0 of the
        # model's spring (on stairs: the plan's transition); in DS the rear leg's base moves at the kick rate.
        lf, d_lf = self.stance_leg(plan, s)
        names = _JOINTS[s.stance_left]
        velocity = {names.stance_leg: d_lf, names.other_leg: rate} if in_ds else {names.stance_leg: d_lf}
        cmd = Commands({names.stance_leg: lf}, velocity)
        return KickOutput(cmd, energy, e_err, rate, self.law.lf.item(0))


# --------------------------------------------------------------------------------------------- swing
@dataclass  # not frozen: made every sample (the module docstring)
class SwingOutput:
    commands: Commands
    tracking_error_m: float  # |p_a - (C p_p + B)| now, m
    clamped: bool
    assist_nm: float = 0.0  # the stance hip's single-support assist (E18), N*m; 0: zero input
    regulator_nm: float = 0.0  # the continuous baseline's stance hip torque, N*m; 0: intermittent
    trim_nm: float = 0.0  # the stance hip's trim of a stairs transition (E21), N*m; 0: off the stairs


class SwingCore:
    """The swing leg on (10): hip torque by PD on the IK of the constraint plus gravity, leg length by
    position target; the stance hip takes ``-compensation`` times the swing hip torque. In DS both hips
    are limp (zero torque): the legs are a closed chain through the floor.

    Beyond seed 1 (errata E18): in swing phase I, before midstance, the energy (12) + (A5) tells whether
    the pendulum will get over the stance foot. Below the floor -- the energy of a midstance at
    ``ss_floor_fraction`` of the target speed; a push backward early in the step, which seed 1's zero
    input in single support cannot answer: the robot rolls back and falls -- the stance hip adds up to
    ``ss_assist_torque_nm`` (in proportion to the deficit over ``ss_assist_band_j``). The torso is held
    level by the boom, so a stance hip torque turning the leg back under it pushes the pendulum forward
    about the foot. Undisturbed walking stays above the floor (no input); the next double support's kick
    and the adaptation (E17) make up the rest. Not on stairs (single support is not conservative while
    the stance leg moves) nor standing or starting.

    The continuous-feedback baseline of ``walker compare`` (``stance_energy_gain_nm_per_j`` > 0,
    params/continuous.yaml, which also turns the kick off): the same swing on (10), and the stance hip
    regulating the energy (12) + (A5) to the plan's target all through single support, every sample --
    the energy goes in by the hip in single support instead of by the rear leg in double support."""

    def __init__(self, robot: RobotParams, swing: SwingParams):
        self.robot, self.p = robot, swing
        self._phase = Phase.DS
        self._held = False  # the lifting foot bore liftoff_load_n at lift-off and is still down
        self._lift = (math.nan, 0.0)  # (time of the last lift-off, s; the length target's offset then, m)
        self._floor: tuple[StepPlan | None, float] = (None, math.nan)  # the assist's floor of a plan
        self.assists = 0  # samples it assisted

    def floor_energy(self, plan: StepPlan) -> float:
        """The assist's floor for ``plan`` (computed once per plan)."""
        if self._floor[0] is not plan:
            speed = self.p.ss_floor_fraction * plan.target_speed_mps
            e = float(midstance_target_energy(plan.C[0], plan.B[0], plan.support_length_m, speed, self.robot))
            self._floor = plan, e
        return self._floor[1]

    @staticmethod
    def _conservative(plan: StepPlan) -> bool:
        """Single support of ``plan`` conserves (12) + (A5): walking (not standing or starting) with the
        stance leg at one length (on stairs it changes length in some steps: StepPlan.stairs)."""
        return plan.mode in (GaitMode.WALK, GaitMode.LAST_STEP) and not plan.stairs

    def _assist(self, s: ModelState, plan: StepPlan) -> float:
        """The stance hip's assist (N*m, <= 0: turning the leg back) in swing phase I of ``plan``."""
        p = self.p
        if not p.ss_assist_torque_nm or not self._conservative(plan):
            return 0.0
        deficit = self.floor_energy(plan) - support_energy(self.robot, s, plan)
        if deficit <= 0.0:
            return 0.0
        return -p.ss_assist_torque_nm * min(deficit / p.ss_assist_band_j, 1.0)

    def _regulate(self, s: ModelState, plan: StepPlan) -> float:
        """The continuous baseline's stance hip torque (N*m) in single support: proportional to the energy
        error against the plan's target, all through the step (negative, turning the leg back, when short)."""
        p = self.p
        if not p.stance_energy_gain_nm_per_j or not self._conservative(plan):
            return 0.0
        error = plan.target_energy_j - support_energy(self.robot, s, plan)
        limit = p.stance_regulator_max_nm
        return clip_scalar(-p.stance_energy_gain_nm_per_j * error, -limit, limit)

    def _stairs_trim(self, s: ModelState, plan: StepPlan) -> float:
        """The stance hip's trim (N*m) in swing phase I of a stairs step (errata E21): the energy (12) +
        (A5) should go from the kick's target at lift-off to the plan's midstance energy at midstance in
        step with the stance leg's transition (``done`` of StepPlan.stance_transition); the trim is
        proportional to what it is short of that (negative, turning the leg back, when short), and limited
        to ``stairs_trim_max_nm`` times ``done``: at lift-off the stance foot has just taken the whole load,
        and a full-torque answer to the kick's shortfall then slid it (a fall at 0.4 m/s on 5 cm stairs)."""
        p = self.p
        if not p.stairs_energy_gain_nm_per_j or not plan.stairs or plan.mode not in (GaitMode.WALK,
                                                                                     GaitMode.LAST_STEP):
            return 0.0
        x, z = s.p_p.tolist()
        done = plan.stance_transition(math.atan2(x, z))[2]
        due = plan.target_energy_j + done * (plan.midstance_energy_j(self.robot) - plan.target_energy_j)
        error = due - support_energy(self.robot, s, plan)
        limit = p.stairs_trim_max_nm * done  # none at lift-off: the foot just took the load
        return clip_scalar(-p.stairs_energy_gain_nm_per_j * error, -limit, limit)

    def _blend(self, lifting: bool, phase: Phase, t_s: float, length: float, rate: float,
               length_now: float) -> tuple[float, float]:
        """The swing leg's length target in phase I with the lift-off blend (E19): the offset of the
        measured length from the constraint's target at lift-off, decaying as exp(-t / tau). The rate
        stays the constraint's: the blend's own rate, offset / tau, would be metres per second for a
        centimetre's offset, which a drive's velocity feedforward cannot carry (an ODrive's +-0.655 m/s
        here) and a velocity limit would fault on."""
        if lifting:
            self._lift = (t_s, length_now - length)
        t0, offset = self._lift
        if phase != SS_I or not offset or not math.isfinite(t_s - t0):
            return length, rate
        off = offset * math.exp(-max(t_s - t0, 0.0) / self.p.liftoff_blend_s)
        return length + off, rate

    def limp(self) -> Commands:
        return Commands(effort={"left_hip": 0.0, "right_hip": 0.0})

    def update(self, s: ModelState, plan: StepPlan, phase: Phase, t_s: float = math.nan) -> SwingOutput:
        """One sample at time ``t_s`` (the sample's stamp, s: the lift-off blend's clock; NaN: no blend)."""
        r, p = self.robot, self.p
        names = _JOINTS[s.stance_left]
        lifting = phase == SS_I and self._phase == DS
        self._phase = phase
        if lifting:
            self._held = float(s.rear_grf[1]) >= p.liftoff_load_n
        swing_down = s.contact_right if s.stance_left else s.contact_left
        self._held = self._held and phase == SS_I and swing_down
        if phase == DS:
            return SwingOutput(self.limp(), 0.0, False)
        k, swing = int(phase) - 1, "right" if s.stance_left else "left"
        # the target on (10) of this swing phase: C for numpy's matrix product, B as floats
        hip_target, hip_rate, length, length_rate, (x_t, z_t), clamped = joint_targets(
            r, plan.C[k], plan.constraints[k][1], s.p_p, s.dp_p, side=swing)
        # the swing hip now, from the measured masses (the IK of the present pose), on floats
        (x_p, z_p), (dx_p, dz_p), p_a, dp_a = s.p_p.tolist(), s.dp_p.tolist(), s.p_a.tolist(), s.dp_a.tolist()
        distance = hypot_scalar(x_p, z_p)
        scale = stance_leg_length(r, distance) / distance
        hip_rel, d_hip_rel = (x_p * scale, z_p * scale), (dx_p * scale, dz_p * scale)
        hip_now, length_now, _ = swing_leg_ik(r, hip_rel, p_a, clamp=True, side=swing)
        if p.liftoff_blend_s > 0.0:
            length, length_rate = self._blend(lifting, phase, t_s, length, length_rate, length_now)
        d_hip_now, _ = swing_leg_ik_velocity(r, hip_rel, p_a, d_hip_rel, dp_a)
        err = math.remainder(hip_target - hip_now, 2 * math.pi)
        torque = p.hip_kp_nm_per_rad * err + p.hip_kd_nms_per_rad * (hip_rate - d_hip_now)
        # gravity on the swing leg about the hip: m_a g r sin(phi), phi = hip angle (pitch held at 0)
        torque += p.gravity_compensation * r.m_a_kg * r.g_mps2 * (p_a[0] - hip_rel[0])
        limit = p.hip_torque_max_nm
        torque = clip_scalar(torque, -limit, limit)
        if self._held:
            torque = 0.0  # the lifting foot still bears load (the first step from standing): torque slides it
        assist = self._assist(s, plan) if phase == SS_I else 0.0
        self.assists += assist != 0.0
        regulator = self._regulate(s, plan)
        trim = self._stairs_trim(s, plan) if phase == SS_I else 0.0
        stance = clip_scalar(-p.stance_hip_compensation * torque + assist + regulator + trim, -limit, limit)
        cmd = Commands({names.other_leg: length - r.l0_m}, {names.other_leg: length_rate},
                       {names.other_hip: torque, names.stance_hip: stance})
        return SwingOutput(cmd, hypot_scalar(p_a[0] - x_t, p_a[1] - z_t), clamped, assist, regulator, trim)


# --------------------------------------------------------------------------------------------- plan
class GaitSequencer:
    """When the energy planner plans, and what (gait.planner.GaitMode).

    A plan is due once at start-up in double support (WALK, or STAND with ``standing``), then at every
    touchdown: WALK; after a stop request the stop step (LAST_STEP, seed 2 FPE), and at its touchdown
    STAND. While standing, a start request makes the first step (START) at once. Requests answer with a
    sentence for the ``~/stop`` / ``~/start`` service response and are kept until they take effect."""

    def __init__(self, standing: bool = False) -> None:
        self.plans = 0
        self.mode = GaitMode.STAND if standing else GaitMode.WALK
        self.stop_requested = False
        self.start_requested = False

    def snapshot(self) -> tuple:
        """The sequencer's state, for :meth:`restore` (a plan that could not be made)."""
        return self.plans, self.mode, self.stop_requested, self.start_requested

    def restore(self, state: tuple) -> None:
        """Back to a :meth:`snapshot`: the plan :meth:`due` asked for was not made, so the gait has not moved
        on (a stop request is still pending, the first plan is still due)."""
        self.plans, self.mode, self.stop_requested, self.start_requested = state

    def request_stop(self) -> tuple[bool, str]:
        """``(accepted, message)``: a stop is planned from the next touchdown on."""
        self.start_requested = False
        if self.mode == GaitMode.STAND:
            return False, "already standing"
        if self.mode == GaitMode.LAST_STEP or self.stop_requested:
            return True, "already stopping: this step is the last"
        self.stop_requested = True
        return True, ("stopping: the step planned at the next touchdown is the last "
                      "(foot-placement estimation)")

    def request_start(self) -> tuple[bool, str]:
        """``(accepted, message)``: standing (or stopping), the gait starts at once (or once standing)."""
        if self.mode in (GaitMode.WALK, GaitMode.START) and not self.stop_requested:
            return False, "already walking"
        self.stop_requested = False
        self.start_requested = True
        if self.mode == GaitMode.STAND:
            return True, "starting: the rear leg turns the hip forward over the front foot"
        return True, "starting once standing: this step is the last of the stop"

    def due(self, phase: Phase, event: Event) -> GaitMode | None:
        """The mode of the plan to make at this sample, or None."""
        if phase != DS:
            return None
        if self.plans == 0:
            mode = self.mode
        elif event == Event.TOUCHDOWN:
            if self.mode == GaitMode.LAST_STEP:
                mode = GaitMode.STAND
            elif self.stop_requested:
                mode, self.stop_requested = GaitMode.LAST_STEP, False
            else:
                mode = GaitMode.WALK
        elif self.mode == GaitMode.STAND and self.start_requested:
            mode, self.start_requested = GaitMode.START, False
        else:
            return None
        self.mode = mode
        self.plans += 1
        return mode


def plan_from(planner: StepPlanner, s: ModelState, speed: float, stride_m: float | None = None,
              mode: GaitMode = GaitMode.WALK, learned_offset_j: float = 0.0) -> StepPlan:
    """The step plan from the state relative to the (new) stance foot, on the planner's terrain;
    ``learned_offset_j``: gait.adapt.EnergyAdapter's offset of the kick's target."""
    t = planner.terrain
    rear = np.array([s.rear_foot_x - s.stance_foot_x, t.height(s.rear_foot_x) - t.height(s.stance_foot_x)])
    if mode == GaitMode.STAND:
        return planner.plan(s.p_p, rear, speed, stride_m).stand(-float(rear[1]))
    last = mode == GaitMode.LAST_STEP
    if last:  # a stop's last step: the FPE stride, on stairs moved off an edge (longer only)
        stride_m = planner.stop_stride(speed).stride_m
    step = planner.terrain_step(s.stance_foot_x, s.rear_foot_x, stride_m, longer_only=last)
    return planner.plan(s.p_p, rear, speed, stride_m, mode, step, learned_offset_j)


# --------------------------------------------------------------------------------------------- all
@dataclass  # not frozen: made every sample (the module docstring)
class Tick:
    """What one sample did: the commands and everything a trial summary or a test wants to see."""

    commands: Commands
    state: ModelState
    phase: Phase
    event: Event
    step_index: int
    plan: StepPlan | None
    kick: KickOutput | None
    swing: SwingOutput | None
    contact: ContactReport | None = None


class WalkerController:
    """The five nodes' logic in one object, for the ROS-free batch runner (``walker sweep``) and tests.
    ``standing``: start standing, waiting for :meth:`start` (``~/start``); :meth:`stop` is ``~/stop``."""

    def __init__(self, robot: RobotParams, gait: GaitParams, swing: SwingParams | None = None,
                 estimator: EstimatorParams | None = None, contact: ContactParams | None = None,
                 standing: bool = False):
        self.robot, self.gait = robot, gait
        self.estimator = StateEstimator.from_params(robot, estimator or EstimatorParams())
        self.contact = ContactMonitor(contact)
        self.planner = StepPlanner(robot, gait)
        self.tracker = PhaseTracker(float(self.planner.events(gait.target_speed_mps).theta_iii),
                                    gait.liftoff_lean_fraction, hold=True)
        self.sequencer = GaitSequencer(standing)
        self.adapter = EnergyAdapter.from_gait(gait)
        self.kick = KickCore(robot, gait)
        self.swing = SwingCore(robot, swing or SwingParams())
        self.target_speed = gait.target_speed_mps
        self.stride: float | None = None  # the step-length command (None: gait.la_iv_m), from the next plan
        self.plan: StepPlan | None = None
        self._last_t: float | None = None

    def stop(self) -> tuple[bool, str]:
        return self.sequencer.request_stop()

    def start(self) -> tuple[bool, str]:
        return self.sequencer.request_start()

    def update(self, t_s: float, position: Mapping[str, float], velocity: Mapping[str, float],
               effort: Mapping[str, float] | None = None) -> Tick:
        s = self.estimator.update(position, velocity, effort)
        phase, event = self.tracker.update(t_s, math.atan2(s.p_p[0], s.p_p[1]), s.double_support)
        contact = self.contact.update(t_s, phase, s.stance_left, by_leg(s.stance_left, s.stance_grf,
                                                                        s.rear_grf), s.hip_z)
        if event == MIDSTANCE and self.plan is not None:
            self.adapter.midstance(self.planner, self.plan, s)
        mode = self.sequencer.due(phase, event)
        if mode is not None:
            self.plan = plan_from(self.planner, s, self.target_speed, self.stride, mode,
                                  self.adapter.offset_j)
            self.tracker.follow(self.plan.theta_iii_rad, self.plan.liftoff_lean_rad,
                                self.plan.mode == GaitMode.STAND, self.plan.mode == GaitMode.LAST_STEP)
        if event in (TOUCHDOWN, LIFT_OFF):
            self.kick.reset()
        dt = 0.0 if self._last_t is None else t_s - self._last_t
        self._last_t = t_s
        kick = swing = None
        if self.plan is not None and dt >= 0.0:
            kick = self.kick.update(s, self.plan, phase, dt, self.tracker.step_index)
            swing = self.swing.update(s, self.plan, phase, t_s)
        commands = merge(kick and kick.commands, swing and swing.commands)
        return Tick(commands, s, phase, event, self.tracker.step_index, self.plan, kick, swing, contact)
