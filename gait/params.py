"""Robot and gait parameters: frozen dataclasses, validated on load.

Every field carries its unit and its physical range (``walker_config.spec``), so one table drives the
YAML checks, the ROS parameter descriptors of the nodes and the refused live sets.
"""

from __future__ import annotations

from dataclasses import dataclass

from walker_config.spec import ParamError, spec

from .terrain import Terrain

__all__ = ["ContactParams", "EstimatorParams", "GaitParams", "NumericalSimParams", "RobotParams",
           "SwingParams"]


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
    foot_mass_kg: float = spec(0.0, "kg", "unsprung mass: the part of a leg below its spring (the foot), "
                               "whose weight the stance spring does not carry (errata E16; the state "
                               "estimator's unsprung_mass_kg is the same foot, for its contact forces)",
                               lo=0.0)
    leg_servo_stiffness_npm: float = spec(0.0, "N/m", "stiffness of the leg actuator's position loop, in "
                                          "series with the spring: it yields F / k under the load F (errata "
                                          "E16); 0: rigid", lo=0.0)

    def __post_init__(self) -> None:
        if not self.leg_min_m < self.l0_m <= self.leg_max_m:
            raise ParamError(f"leg_min_m < l0_m <= leg_max_m must hold, got {self.leg_min_m} / "
                             f"{self.l0_m} / {self.leg_max_m}")
        if self.foot_mass_kg >= self.m_a_kg:
            raise ParamError(f"foot_mass_kg ({self.foot_mass_kg}) must be less than the leg's mass m_a_kg "
                             f"({self.m_a_kg})")
        if self.leg_com_at_l0_m >= self.l0_m:
            raise ParamError(f"leg_com_at_l0_m ({self.leg_com_at_l0_m}) must be shorter than the leg "
                             f"l0_m ({self.l0_m})")

    @property
    def total_mass_kg(self) -> float:
        return self.m_p_kg + self.m_a_kg

    @property
    def leg_compliance_mpn(self) -> float:
        """Deflection per newton of the stance leg's spring and its actuator's position loop in series."""
        servo = self.leg_servo_stiffness_npm
        return 1.0 / self.k0_npm + (1.0 / servo if servo else 0.0)

    def leg_spring_energy(self, compression_m: float) -> float:
        """(A5) for the spring at ``compression_m`` and the servo in series with it, which carries the same
        force ``F = k0 c``: ``F^2 / 2 k0 + F^2 / 2 ks`` (errata E16); 0 when not compressed."""
        force = self.k0_npm * max(compression_m, 0.0)
        return 0.5 * force * force * self.leg_compliance_mpn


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
    adapt_gain: float = spec(0.0, "1", "step-to-step adaptation of the kick's target: this share of the "
                             "energy gap between each walking midstance and its target is added to the "
                             "next plans' target (gait.adapt, docs/errata.md E17); 0: off", lo=0.0, hi=1.0)
    adapt_window_mps: float = spec(0.15, "m/s", "midstance speed errors larger than this are disturbances "
                                   "(a push), not bias: not learned from", lo=0.0, lo_open=True)
    adapt_limit_j: float = spec(0.5, "J", "the learned offset stays within +- this", lo=0.0)
    adapt_clip_mps: float = spec(0.02, "m/s", "a midstance error counts at most this much: a push inside "
                                 "the window moves the offset no further than this error would", lo=0.0,
                                 lo_open=True)
    adapt_settle_steps: int = spec(3, "", "walking midstances not learned from after a start or a change "
                                   "of the target speed (transients, not bias)", lo=0, hi=100)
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
    ss_assist_torque_nm: float = spec(0.0, "N*m", "beyond seed 1 (docs/errata.md E18): before midstance, "
                                      "when the energy (12) + (A5) is below what reaches midstance at "
                                      "ss_floor_fraction of the target speed (a push backward), the stance "
                                      "hip adds up to this torque, turning the stance leg back under the "
                                      "torso the boom holds level: it pushes the pendulum forward. 0: zero "
                                      "input in single support, as seed 1", lo=0.0)
    ss_floor_fraction: float = spec(0.5, "1", "the assist's floor: the energy of a midstance at this share "
                                    "of the target speed", lo=0.0, hi=1.0)
    ss_assist_band_j: float = spec(0.1, "J", "the assist's full torque this far below the floor, in "
                                   "proportion up to it", lo=0.0, lo_open=True)
    liftoff_blend_s: float = spec(0.0, "s", "beyond seed 1 (docs/errata.md E19): at lift-off the swing leg's "
                                  "length target starts from the leg's measured length and reaches the "
                                  "constraint's (10) with this time constant (an exponential blend of the "
                                  "position; the rate command stays the constraint's), instead "
                                  "of stepping to it: the lift-off pose is predicted at touchdown and misses "
                                  "(10) by 1-2 cm, which the stiff leg servo answered with a 1-2 kN jerk. "
                                  "0: step, as seed 1", lo=0.0, hi=0.2)
    stance_energy_gain_nm_per_j: float = spec(0.0, "N*m/J", "the continuous-feedback baseline (`walker "
                                              "compare`, params/continuous.yaml; not seed 1): all through "
                                              "single support the stance hip adds -this * (the plan's target "
                                              "energy - (12) + (A5)), turning the leg back under the torso "
                                              "when short and braking when over. 0: off (the intermittent "
                                              "controller: zero input in single support)", lo=0.0)
    stance_regulator_max_nm: float = spec(10.0, "N*m", "limit on the baseline's stance hip torque",
                                          lo=0.0, lo_open=True)
    stairs_energy_gain_nm_per_j: float = spec(0.0, "N*m/J", "beyond seed 2 (docs/errata.md E21): on stairs, "
                                              "while the stance leg changes length before midstance, the "
                                              "stance hip adds -this * (the energy (12) + (A5) due by the "
                                              "transition's progress - the energy now): from the kick's "
                                              "target at lift-off to the plan's midstance energy at "
                                              "midstance. 0: seed 2's open transition (the kick's target "
                                              "alone)", lo=0.0)
    stairs_trim_max_nm: float = spec(8.0, "N*m", "limit on that stairs trim at midstance; it grows with the "
                                     "transition's progress from 0 at lift-off (10 N*m slid the stance foot "
                                     "at 0.4 m/s on 5 cm stairs)", lo=0.0, lo_open=True)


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


