"""The walker's own topic payloads as records: frozen dataclasses of scalar fields (floats, ints, bools),
one per topic, named as the walker_interfaces messages that carry them (msgs_py.typed) and with their fields
in the messages' order.

Every record starts with ``stamp_sec`` and ``stamp_nanosec``: the stamp of the sensor sample it was
computed from (the message's ``builtin_interfaces/Time stamp``), so a consumer can tell how old it is and a
bridge can measure sensor->command latency.

The conversions: msgs_py.typed to and from the typed messages and their CDR (the live graph, the bags);
msgs_py.labelled from the labelled ``std_msgs/Float64MultiArray`` the graph published before the typed
messages (bags recorded before 2026-12-20). Both raise :class:`CodecError` naming the topic and the field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = [
    "RECORDS",
    "CodecError",
    "EnergyStatus",
    "StepSummary",
    "WalkerPhase",
    "WalkerPlan",
    "WalkerState",
    "stamp_ns",
]


def stamp_ns(sec: int, nanosec: int) -> int:
    """A ``(sec, nanosec)`` stamp (a record's, or a message header's) as integer nanoseconds: exact, so it
    keys a sample across topics."""
    return int(sec) * 1_000_000_000 + int(nanosec)


class CodecError(ValueError):
    """A message that does not match its topic's contract. ``topic`` and ``field`` name the culprit."""

    def __init__(self, topic: str, field: str | None, reason: str):
        self.topic, self.field, self.reason = topic, field, reason
        where = f"{topic}: field {field!r}" if field else topic
        super().__init__(f"{where}: {reason}")


@dataclass(frozen=True)
class _Record:
    """Base of the walker records: the stamp."""

    stamp_sec: int = 0
    stamp_nanosec: int = 0

    @property
    def stamp_s(self) -> float:
        return self.stamp_sec + 1e-9 * self.stamp_nanosec

    @property
    def stamp_ns(self) -> int:
        return stamp_ns(self.stamp_sec, self.stamp_nanosec)


@dataclass(frozen=True)
class WalkerState(_Record):
    """``/walker/state``: the seed-1 model state, relative to the stance foot (state_estimator)."""

    stance_left: bool = True
    x_p_m: float = 0.0
    z_p_m: float = 0.0
    dx_p_mps: float = 0.0
    dz_p_mps: float = 0.0
    x_a_m: float = 0.0
    z_a_m: float = 0.0
    dx_a_mps: float = 0.0
    dz_a_mps: float = 0.0
    stance_foot_x_m: float = 0.0
    rear_foot_x_m: float = 0.0
    stance_spring_m: float = 0.0
    rear_spring_m: float = 0.0
    contact_left: bool = False
    contact_right: bool = False
    # the floor's force on the stance and on the other foot, world (x forward, z up), N: gait.contact
    # from the spring and the hip torque; 0 for a foot the estimator counts in the air
    grf_stance_x_n: float = 0.0
    grf_stance_z_n: float = 0.0
    grf_rear_x_n: float = 0.0
    grf_rear_z_n: float = 0.0
    hip_z_m: float = 0.0  # hip height over the floor (the boom's boom_z), m

    @property
    def double_support(self) -> bool:
        return self.contact_left and self.contact_right


@dataclass(frozen=True)
class WalkerPhase(_Record):
    """``/walker/phase``: gait phase (gait.phase.Phase) and the event that entered it (phase_detector)."""

    phase: int = 0
    event: int = 0
    step_index: int = 0
    time_in_phase_s: float = 0.0
    contact_event: int = 0  # gait.contact.ContactKind: 0 none, 1 slip, 2 early lift-off, 3 fall
    contact_event_left: bool = False  # the leg it names: True left, False right (with contact_event != 0)


@dataclass(frozen=True)
class WalkerPlan(_Record):
    """``/walker/plan``: one step's constraint (10) per swing phase and the kick target (energy_planner).

    ``c<k>_<row><col>`` is ``C_a`` of swing phase k (1 = I, 2 = II, 3 = III), ``b<k>_<x|z>`` its ``B_a``.
    ``mode`` (gait.planner.GaitMode): 0 walk, 1 the last step of a stop, 2 standing, 3 the first step
    from standing; ``liftoff_lean_rad``: lift-off at minus this lean (0: the phase detector's own rule);
    ``stride_m``: the step length planned; on stairs ``rise_m`` (the landing point's height over the
    stance foot) and the stance leg's forced displacement at the plan and from midstance on,
    ``stance_lf_start_m`` / ``stance_lf_end_m`` (2: these six added).
    """

    step_index: int = 0
    stance_left: bool = True
    target_speed_mps: float = 0.0
    target_energy_j: float = 0.0
    support_length_m: float = 0.0
    theta_iii_rad: float = 0.0
    c1_xx: float = 1.0
    c1_xz: float = 0.0
    c1_zx: float = 0.0
    c1_zz: float = 1.0
    b1_x: float = 0.0
    b1_z: float = 0.0
    c2_xx: float = 1.0
    c2_xz: float = 0.0
    c2_zx: float = 0.0
    c2_zz: float = 1.0
    b2_x: float = 0.0
    b2_z: float = 0.0
    c3_xx: float = 1.0
    c3_xz: float = 0.0
    c3_zx: float = 0.0
    c3_zz: float = 1.0
    b3_x: float = 0.0
    b3_z: float = 0.0
    mode: int = 0
    liftoff_lean_rad: float = 0.0
    stride_m: float = 0.0
    rise_m: float = 0.0
    stance_lf_start_m: float = 0.0
    stance_lf_end_m: float = 0.0

    def constraint(self, swing_phase: int) -> tuple[tuple[tuple[float, float], tuple[float, float]],
                                                      tuple[float, float]]:
        """``(C_a, B_a)`` of swing phase 1, 2 or 3 as nested tuples."""
        if swing_phase not in (1, 2, 3):
            raise ValueError(f"swing phase must be 1, 2 or 3, got {swing_phase}")
        g = lambda name: getattr(self, f"{name[0]}{swing_phase}_{name[1:]}")  # noqa: E731
        return ((g("cxx"), g("cxz")), (g("czx"), g("czz"))), (g("bx"), g("bz"))


@dataclass(frozen=True)
class EnergyStatus(_Record):
    """``/walker/energy``: the energies of (14) and the kick of (15) (kick_controller)."""

    step_index: int = 0
    energy_j: float = 0.0
    target_energy_j: float = 0.0
    energy_error_j: float = 0.0
    kick_rate_mps: float = 0.0
    kick_displacement_m: float = 0.0


@dataclass(frozen=True)
class StepSummary(_Record):
    """``/walker/steps``: one step, from its touchdown to the next (kick_controller; gait.steps.Step).

    Published at the touchdown that ends the step. ``midstance_speed_mps`` is the estimated torso speed at
    midstance (the state's ``dx_p_mps``; a trial's own figures use ``/odom``); NaN where the step has
    none. ``stride_m`` is NaN for the first step."""

    index: int = 0
    midstance_speed_mps: float = math.nan
    target_speed_mps: float = math.nan
    stride_m: float = math.nan
    period_s: float = math.nan
    energy_ds_j: float = math.nan
    energy_ss_i_j: float = math.nan
    energy_ss_ii_j: float = math.nan
    energy_ss_iii_j: float = math.nan
    kick_work_j: float = math.nan
    stance_foot_x_m: float = 0.0
    terrain_height_m: float = 0.0


#: every record class, in the order of the topics that carry them
RECORDS = (WalkerState, WalkerPhase, WalkerPlan, EnergyStatus, StepSummary)
