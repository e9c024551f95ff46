"""Robot and gait parameters: frozen dataclasses, validated on load.

Every field carries its unit and its physical range in the dataclass metadata (``spec(...)``), so one
table drives the YAML validation here and, later, the ROS parameter descriptors of the nodes.

Errors name the file and the key: ``ParamError: params/robot.yaml: m_p_kg: must be > 0, got -1.0``.
An unknown key is an error (a typo must not silently fall back to a default).

This module imports only the standard library; YAML parsing (PyYAML) is imported inside
:func:`load_yaml` only, so the control-law modules of ``gait/`` stay free of it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

__all__ = [
    "ContactParams",
    "EstimatorParams",
    "GaitParams",
    "NumericalSimParams",
    "ParamError",
    "RobotParams",
    "SwingParams",
    "from_mapping",
    "load_yaml",
    "param_specs",
    "unwrap_ros_params",
]


class ParamError(ValueError):
    """A parameter file or mapping holds an unknown key, a wrong type or a non-physical value."""


def spec(default: Any, unit: str, doc: str, *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False, choices: tuple[str, ...] | None = None) -> Any:
    """A dataclass field with its unit, description and admissible range (``lo``/``hi`` inclusive
    unless ``lo_open``)."""
    return field(default=default, metadata={"unit": unit, "doc": doc, "lo": lo, "hi": hi,
                                            "lo_open": lo_open, "choices": choices})


def _check_field(f: dataclasses.Field, value: Any) -> Any:
    """Type-check and range-check one value; return it converted to the field's type."""
    default = f.default
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParamError(f"must be true or false, got {value!r}")
        return value
    if isinstance(default, str):
        if not isinstance(value, str):
            raise ParamError(f"must be a string, got {value!r}")
        choices = f.metadata.get("choices")
        if choices and value not in choices:
            raise ParamError(f"must be one of {', '.join(choices)}, got {value!r}")
        return value
    # numeric
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParamError(f"must be a number ({f.metadata.get('unit', '')}), got {value!r}")
    value = type(default)(value) if isinstance(default, float) else value
    if isinstance(default, int) and not isinstance(value, int):
        raise ParamError(f"must be an integer, got {value!r}")
    if not math.isfinite(value):
        raise ParamError(f"must be finite, got {value!r}")
    lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
    if lo is not None:
        if f.metadata.get("lo_open") and not value > lo:
            raise ParamError(f"must be > {lo}, got {value!r}")
        if not value >= lo:
            raise ParamError(f"must be >= {lo}, got {value!r}")
    if hi is not None and not value <= hi:
        raise ParamError(f"must be <= {hi}, got {value!r}")
    return value


@dataclass(frozen=True)
class RobotParams:
    """The boom-constrained planar biped (DESIGN §2; seed 1 Table V defaults)."""

    m_p_kg: float = spec(9.58, "kg", "pendulum mass: robot minus the swing leg (torso + stance leg)",
                         lo=0.0, lo_open=True)
    m_a_kg: float = spec(0.70, "kg", "swing-leg mass, at the leg CoM", lo=0.0, lo_open=True)
    l0_m: float = spec(0.485, "m", "natural leg length, hip to foot", lo=0.0, lo_open=True, hi=2.0)
    g_mps2: float = spec(9.81, "m/s^2", "gravitational acceleration (magnitude)", lo=0.0, lo_open=True)
    k0_npm: float = spec(10000.0, "N/m", "leg series-spring stiffness", lo=0.0, lo_open=True)
    c0_nspm: float = spec(500.0, "N*s/m", "leg damper in parallel with the spring", lo=0.0)
    leg_com_at_l0_m: float = spec(0.24, "m", "hip to leg CoM at natural length", lo=0.0, lo_open=True)
    leg_com_length_ratio: float = spec(0.5, "1", "d(hip-to-CoM distance)/d(leg length): share of the "
                                       "leg mass that moves with the prismatic joint", lo=0.0, hi=1.0)
    leg_min_m: float = spec(0.33, "m", "shortest leg (hip to foot) the prismatic joint reaches",
                            lo=0.0, lo_open=True)
    leg_max_m: float = spec(0.53, "m", "longest leg (hip to foot) the prismatic joint reaches",
                            lo=0.0, lo_open=True)
    swing_mass_at_foot: bool = spec(False, "", "True: the swing mass sits at the foot (seed 1 Table IV, "
                                    "numerical simulation); False: at the leg CoM (Table V)")

    def __post_init__(self) -> None:
        if not self.leg_min_m < self.l0_m <= self.leg_max_m:
            raise ParamError(f"leg_min_m < l0_m <= leg_max_m must hold, got {self.leg_min_m} / "
                             f"{self.l0_m} / {self.leg_max_m}")
        if self.leg_com_at_l0_m >= self.l0_m:
            raise ParamError(f"leg_com_at_l0_m ({self.leg_com_at_l0_m}) must be shorter than the leg "
                             f"l0_m ({self.l0_m})")

    @property
    def total_mass_kg(self) -> float:
        return self.m_p_kg + self.m_a_kg


@dataclass(frozen=True)
class GaitParams:
    """Swing-trajectory event parameters (seed 1 Table III) and the kick law (eq 15)."""

    la_ii_m: float = spec(0.085, "m", "x of p_a^ii relative to p_p^ii at midstance (13a)", lo=-0.5, hi=0.5)
    ha_ii_m: float = spec(0.280, "m", "z of p_a^ii: swing-mass height at midstance (13a)", lo=0.0)
    ha_iii_m: float = spec(0.032, "m", "z of p_a^iii: swing-end clearance (13c)", lo=0.0, lo_open=True)
    la_iv_m: float = spec(0.30, "m", "stride: x of p_a^iv (13b)", lo=0.0, lo_open=True)
    condition: str = spec("condition_2", "", "holonomic-constraint form: condition_2 (B_a = 0, exact) "
                          "or condition_1 (B_a = (0, b_z))", choices=("condition_1", "condition_2"))
    condition1_bz_m: float = spec(0.03, "m", "Condition 1's fifth equation: the height b_z of the "
                                  "ellipse centre, B_a = (0, b_z), in every phase (docs/errata.md E6)",
                                  lo=-1.0, hi=1.0)
    target_speed_mps: float = spec(0.3, "m/s", "midstance horizontal speed to track", lo=0.0, hi=2.0)
    liftoff_lean_fraction: float = spec(1.0, "1", "lift-off when the pendulum's lean over the new stance "
                                        "foot reaches -fraction * theta_iii (gait.phase)", lo=0.0,
                                        lo_open=True, hi=1.0)
    kp: float = spec(0.6, "(m/s)/J", "kick law proportional gain, eq (15)", lo=0.0)
    ki: float = spec(0.0, "(m/s)/(J*s)", "kick law integral gain, eq (15)", lo=0.0)
    kd: float = spec(0.0, "m/J", "kick law derivative gain, eq (15)", lo=0.0)
    kick_rate_max_mps: float = spec(1.0, "m/s", "limit on |dl_f/dt|", lo=0.0, lo_open=True)
    lf_max_m: float = spec(0.05, "m", "largest forced displacement l_f of the kicking leg", lo=0.0)
    lf_min_m: float = spec(0.0, "m", "most negative l_f: below 0 the kicker may retract its leg",
                           lo=-0.2, hi=0.0)
    energy_offset_j: float = spec(0.0, "J", "constant offset added to the target energy (seed 1 §4.1.2 "
                                  "calibrates one at 0.3 m/s)", lo=-100.0, hi=100.0)
    midstance_compression: bool = spec(True, "", "target the compressed midstance leg length instead of "
                                       "the literal (0, l0) of §4 (docs/errata.md E8)")
    kick_from_step: int = spec(1, "", "the kick acts in the double supports from this step on; step 0 is "
                               "the start, which a start push launches (0: kick from standing)", lo=0)
    liftoff_catch_up: bool = spec(True, "", "in DS, control the energy left once the lifted leg has caught "
                                  "up with the constraint (momentum balance, docs/errata.md E14)")
    ha_iii_stride_exponent: float = spec(2.5, "1", "a step-length command L (seed 2 eq 1) plans with the "
                                         "clearance ha_iii_m * (L / la_iv_m) ** this: a longer stride lifts "
                                         "the foot higher at event iii", lo=0.0, hi=5.0)
    start_standing: bool = spec(False, "", "the energy planner's first plan stands: the robot waits in "
                                "double support for ~/start (the sim bridge's keyframe: standing, no push)")
    terrain: str = spec("flat", "", "the ground ahead (seed 2 §4's terrain hint): flat, or stairs:H:N -- N "
                        "steps of H m up, then down (gait.terrain)")
    foothold_margin_m: float = spec(0.08, "m", "on stairs the stride is moved so the foot lands at least "
                                    "this far from a step edge", lo=0.0, hi=0.2)
    riser_margin_m: float = spec(0.15, "m", "on stairs a foot lands at least this far before a riser: it "
                                 "swings up over it next", lo=0.0, hi=0.3)
    stance_leg_omega_radps: float = spec(25.0, "rad/s", "stairs: the stance leg's transition to its new "
                                         "length follows a critically damped filter of this bandwidth "
                                         "(seed 2 §4's PD filter on a step reference)", lo=1.0, hi=200.0)
    stop_energy_margin_j: float = spec(0.3, "J", "the stop step (seed 2 B.10, gait.fpe) is planned to leave "
                                       "the robot this much short of the energy to rise upright over the "
                                       "new foot, so it settles back into double support", lo=0.0, hi=5.0)
    start_liftoff_lean_rad: float = spec(0.04, "rad", "the first step from standing lifts off when the "
                                         "lean over the front foot reaches minus this (the kick has moved "
                                         "the hip forward)", lo=0.0, lo_open=True, hi=0.5)
    start_lean_rate_radps: float = spec(0.3, "rad/s", "the first push from standing turns the hip forward "
                                        "about the front foot at this rate (gait.controller.KickCore)",
                                        lo=0.0, lo_open=True, hi=3.0)

    def validate_against(self, robot: RobotParams) -> None:
        """Cross-file checks: raise ParamError naming the key when the gait cannot fit the robot."""
        if self.la_iv_m >= 2.0 * robot.l0_m:
            raise ParamError(f"la_iv_m: stride {self.la_iv_m} m is longer than two legs "
                             f"(2 * l0_m = {2 * robot.l0_m} m)")
        if self.ha_iii_m >= self.la_iv_m:
            raise ParamError(f"ha_iii_m: clearance {self.ha_iii_m} m must be below the stride "
                             f"la_iv_m {self.la_iv_m} m (13c)")
        from .terrain import Terrain  # here: gait.terrain imports this module

        Terrain.parse(self.terrain)
        if self.ha_ii_m >= robot.l0_m:
            raise ParamError(f"ha_ii_m: midstance swing height {self.ha_ii_m} m must be below the hip "
                             f"(l0_m = {robot.l0_m} m)")


@dataclass(frozen=True)
class SwingParams:
    """The swing leg's servo (gait.controller.SwingCore): hip torque from a PD on the constraint's IK."""

    hip_kp_nm_per_rad: float = spec(150.0, "N*m/rad", "swing hip stiffness", lo=0.0)
    hip_kd_nms_per_rad: float = spec(4.0, "N*m*s/rad", "swing hip damping", lo=0.0)
    gravity_compensation: float = spec(1.0, "1", "fraction of the swing leg's weight torque fed forward",
                                       lo=0.0, hi=1.0)
    stance_hip_compensation: float = spec(1.0, "1", "stance hip torque = -this * swing hip torque, so the "
                                          "torso (and the boom) takes no net hip reaction", lo=0.0, hi=1.0)
    hip_torque_max_nm: float = spec(18.0, "N*m", "limit on every hip torque command", lo=0.0, lo_open=True)
    liftoff_load_n: float = spec(20.0, "N", "a foot still carrying this much at lift-off (the first step "
                                 "from standing) swings only once it is off the ground: torque would slide "
                                 "it", lo=0.0)


@dataclass(frozen=True)
class EstimatorParams:
    """Contact detection of the state estimator (gait.estimator)."""

    contact_on_m: float = spec(0.002, "m", "spring compression above which a foot is on the ground", lo=0.0)
    contact_off_m: float = spec(0.001, "m", "compression below which it has left (hysteresis)", lo=0.0)
    unsprung_mass_kg: float = spec(0.34, "kg", "leg mass below the spring (the foot link; robot.xml "
                                   "0.34 kg): its weight reaches the floor without passing the spring "
                                   "(gait.contact)", lo=0.0)

    def __post_init__(self) -> None:
        if self.contact_off_m > self.contact_on_m:
            raise ParamError(f"contact_off_m ({self.contact_off_m}) must not exceed contact_on_m "
                             f"({self.contact_on_m})")

    def validate_against(self, robot: RobotParams) -> None:
        if self.unsprung_mass_kg > robot.m_a_kg:
            raise ParamError(f"unsprung_mass_kg: {self.unsprung_mass_kg} kg below the spring is more than "
                             f"the whole leg (m_a_kg = {robot.m_a_kg} kg)")


@dataclass(frozen=True)
class ContactParams:
    """The contact checks of seed 2 App. A.5 (gait.contact.ContactMonitor): (A.9) F_z > 0, (A.10)
    |F_x| < mu F_z, and the fall height."""

    friction_mu: float = spec(1.0, "1", "floor friction coefficient of the cone (A.10); the sim floor's and "
                              "feet's MuJoCo sliding friction is 1.0", lo=0.0, lo_open=True, hi=10.0)
    unloaded_below_n: float = spec(10.0, "N", "estimated vertical force below which a foot counts as "
                                   "unloaded (A.9 with a margin for the estimate's noise)", lo=0.0, hi=1000.0)
    violation_samples: int = spec(5, "", "consecutive samples a violation must last before it is an event",
                                  lo=1, hi=10000)
    fall_height_m: float = spec(0.35, "m", "hip height over the floor (boom_z) below which the walker has "
                                "fallen (sim_bridge.falls checks the same height on the sim's torso)", lo=0.0)


@dataclass(frozen=True)
class NumericalSimParams:
    """The seed-1 two-mass numerical simulation (§4.1, App. A)."""

    dt_s: float = spec(1e-4, "s", "explicit-Euler step", lo=0.0, lo_open=True, hi=0.01)
    duration_s: float = spec(10.0, "s", "simulated time per run", lo=0.0, lo_open=True)
    fall_height_m: float = spec(0.25, "m", "pendulum height below which the walker has fallen", lo=0.0)


_P = TypeVar("_P", RobotParams, GaitParams, EstimatorParams, ContactParams, NumericalSimParams)


def param_specs(cls: type) -> dict[str, Mapping[str, Any]]:
    """Field name -> {default, unit, doc, lo, hi, choices}: for docs and ROS parameter descriptors."""
    return {f.name: {"default": f.default, **f.metadata} for f in dataclasses.fields(cls)}


def from_mapping(cls: type[_P], data: Mapping[str, Any] | None, source: str = "<mapping>") -> _P:
    """Build ``cls`` from a mapping; missing keys keep their defaults.

    Raises ParamError naming ``source`` and the key for an unknown key, a wrong type or an out-of-range
    value.
    """
    data = {} if data is None else data
    if not isinstance(data, Mapping):
        raise ParamError(f"{source}: expected a mapping of parameter names to values, "
                         f"got {type(data).__name__}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in data.items():
        if key not in fields:
            close = [n for n in fields if n.split("_")[0] == str(key).split("_")[0]]
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise ParamError(f"{source}: unknown key {key!r} for {cls.__name__}{hint}")
        try:
            kwargs[key] = _check_field(fields[key], value)
        except ParamError as err:
            raise ParamError(f"{source}: {key}: {err}") from None
    try:
        return cls(**kwargs)
    except ParamError as err:
        raise ParamError(f"{source}: {err}") from None


def load_yaml(cls: type[_P], path: str | Path, section: str | None = None) -> _P:
    """Load ``cls`` from a YAML file (optionally from one top-level ``section``)."""
    import yaml  # PyYAML: the only non-stdlib import of this module, kept local

    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ParamError(f"{path}: cannot read parameter file: {err.strerror}") from err
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise ParamError(f"{path}: not valid YAML: {err}") from err
    if section is not None:
        if not isinstance(data, Mapping) or section not in data:
            raise ParamError(f"{path}: missing top-level section {section!r}")
        data = data[section]
    return from_mapping(cls, unwrap_ros_params(data), str(path))


def unwrap_ros_params(data: Any) -> Any:
    """Accept the ROS 2 params-file layout ``{"/**": {"ros__parameters": {...}}}`` (or one node name
    in place of ``/**``), so one YAML file serves both ``--params-file`` and the ROS-free tools."""
    if isinstance(data, Mapping) and len(data) == 1:
        (inner,) = data.values()
        if isinstance(inner, Mapping) and set(inner) == {"ros__parameters"}:
            return inner["ros__parameters"]
    return data
