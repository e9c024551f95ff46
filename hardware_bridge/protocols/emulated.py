"""Pure device models of the motors and the sensor board, for the CAN emulator.

No bus, no threads, no clock: the emulator feeds each model the frames it receives and the time
(``now_s``, any monotonic seconds), passes the returned replies on, and asks the models what the actuators
do (:meth:`MitMotorModel.torque`, :meth:`OdriveAxisModel.output`) after setting the plant state
(``set_state``). Latency and bus timing are the emulator's business, not the models'.

* :class:`MitMotorModel` follows Ben Katz's firmware (github.com/bgkatz/motorcontrol, commit 3586419:
  ``Core/Src/stm32f4xx_it.c`` CAN handler, ``Core/Src/fsm.c``): every frame addressed to the motor gets a
  reply packed *before* the frame is acted on; enter/exit/zero special frames; exiting motor mode zeroes the
  commands; zeroing acts in rest mode only; a CAN timeout zeroes the commands (limp). The impedance law is
  ``kp (p_des - p) + kd (v_des - v) + t_ff``, limited to +-t_max. One deliberate difference: commands that
  arrive in rest mode are dropped, where the firmware keeps and applies them on the next enter (which
  :meth:`~hardware_bridge.protocols.mit.MitDriver.poll` makes harmless on real motors).
* :class:`OdriveAxisModel` follows the CANSimple behaviour of ODrive firmware 0.6 / 0.5 (see
  :mod:`~hardware_bridge.protocols.odrive`): RTR requests are answered, set commands latched, Estop disarms
  to IDLE with ESTOP_REQUESTED, Clear_Errors clears, closed loop is refused while an error is present or the
  axis is not calibrated. Set_Axis_State(FULL_CALIBRATION_SEQUENCE) runs MOTOR_CALIBRATION then
  ENCODER_OFFSET_CALIBRATION, each for its time on the clock of ``now_s`` (``heartbeat(now_s)`` and every
  frame advance it), the heartbeat reporting the task, then IDLE: 0.6 with procedure_result SUCCESS (BUSY
  while running); a phase resistance out of range (``phase_resistance_ohm``) fails the motor calibration
  (0.6: procedure_result PHASE_RESISTANCE_OUT_OF_RANGE and CALIBRATION_ERROR; 0.5: the motor error, its
  heartbeat flag). A new Set_Axis_State or an Estop cancels a running calibration. The shaft does not turn.
* :class:`SensorBoardModel` answers SYNC with the sensor-board frames of the values it was given.
"""

from __future__ import annotations

import math
import random as _random
from collections.abc import Mapping
from dataclasses import dataclass

from . import odrive
from .base import Frame, clamp
from .mit import (
    ENTER_MOTOR_MODE,
    EXIT_MOTOR_MODE,
    MIT_MODELS,
    REPLY_LENGTHS,
    SET_ZERO_POSITION,
    MitCodec,
    MitLimits,
)
from .sensors import DEFAULT_BASE_ID, DEFAULT_SYNC_ID, SensorBoard

_ZERO_COMMAND = (0.0, 0.0, 0.0, 0.0, 0.0)
# ODrive: the tasks a requested calibration state runs, in order (hall and index steps: not modelled)
_CALIBRATION_TASKS = {
    odrive.AXIS_STATE_FULL_CALIBRATION_SEQUENCE: (odrive.AXIS_STATE_MOTOR_CALIBRATION,
                                                  odrive.AXIS_STATE_ENCODER_OFFSET_CALIBRATION),
    odrive.AXIS_STATE_MOTOR_CALIBRATION: (odrive.AXIS_STATE_MOTOR_CALIBRATION,),
    odrive.AXIS_STATE_ENCODER_OFFSET_CALIBRATION: (odrive.AXIS_STATE_ENCODER_OFFSET_CALIBRATION,),
}


def _check_drop(drop_replies: float, rng: _random.Random | None) -> _random.Random | None:
    if not 0.0 <= drop_replies <= 1.0:
        raise ValueError(f"drop_replies must be a probability in [0, 1], got {drop_replies}")
    if drop_replies > 0.0 and rng is None:
        raise ValueError("drop_replies > 0 needs an injected random.Random (random=...)")
    return rng


class MitMotorModel:
    """One MIT-mode motor (Katz firmware / CubeMars AK in MIT mode).

    Injectable faults and readings: ``error_code`` (reported in 8-byte replies; nonzero also makes the
    motor limp), ``temperature_c``, ``bus_voltage_v`` (7-byte replies), ``drop_replies`` (probability that
    a reply is lost; needs ``random``), ``encoder_fault`` (what the replies report instead of the
    measurement: ``{"position": rad, "velocity": rad/s}``, either; clamped to the frame's range, as every
    reply value is; the motor's own loop still acts on the measurement).
    """

    def __init__(
        self,
        motor_id: int,
        limits: MitLimits | str = "AK80-9",
        *,
        master_id: int = 0,
        reply_len: int = 8,
        timeout_s: float | None = 0.1,
        random: _random.Random | None = None,
        drop_replies: float = 0.0,
        temperature_c: float = 25.0,
        error_code: int = 0,
        bus_voltage_v: float = 24.0,
    ):
        if reply_len not in REPLY_LENGTHS:
            raise ValueError(f"reply_len must be one of {REPLY_LENGTHS}, got {reply_len}")
        self.motor_id = motor_id
        self.limits = MIT_MODELS[limits] if isinstance(limits, str) else limits
        self.codec = MitCodec(self.limits)
        self.master_id = master_id
        self.reply_len = reply_len
        self.timeout_s = timeout_s  # None or 0: no CAN timeout (firmware CAN_TIMEOUT = 0)
        self.random = _check_drop(drop_replies, random)
        self.drop_replies = drop_replies
        self.temperature_c = temperature_c
        self.error_code = error_code
        self.bus_voltage_v = bus_voltage_v
        self.enabled = False
        self.command: tuple[float, float, float, float, float] = _ZERO_COMMAND  # p, v, kp, kd, t (decoded)
        self.last_command_s: float | None = None
        self.zero_offset_rad = 0.0
        self._position_rad = 0.0  # plant (encoder) position, before the zero offset
        self._velocity_rad_s = 0.0
        self.encoder_fault: dict[str, float] = {}

    @property
    def position_rad(self) -> float:
        """The position the motor reports (plant position minus the zero offset)."""
        return self._position_rad - self.zero_offset_rad

    @property
    def velocity_rad_s(self) -> float:
        return self._velocity_rad_s

    def set_state(self, position_rad: float, velocity_rad_s: float) -> None:
        """The plant's joint state on the motor side (what the encoder measures)."""
        self._position_rad = position_rad
        self._velocity_rad_s = velocity_rad_s

    def torque(self, now_s: float) -> float:
        """The torque the motor applies now: the impedance law on the latched command, +-t_max; 0 when in
        rest mode, faulted, never commanded, or when no command arrived for ``timeout_s``."""
        if not self.enabled or self.error_code or self.last_command_s is None:
            return 0.0
        if self.timeout_s and now_s - self.last_command_s > self.timeout_s:
            return 0.0
        p_des, v_des, kp, kd, t_ff = self.command
        tau = kp * (p_des - self.position_rad) + kd * (v_des - self._velocity_rad_s) + t_ff
        return clamp(tau, -self.limits.t_max, self.limits.t_max)

    def handle(self, frame: Frame, now_s: float) -> list[Frame]:
        """Act on one received frame; return the reply (``[]`` if not addressed to this motor, or dropped)."""
        if frame.is_remote or frame.arbitration_id != self.motor_id:
            return []
        reply = self._reply(now_s)  # the firmware packs the reply before it acts on the frame
        data = frame.data
        if len(data) == 8:
            self._act(data, now_s)
        if self.drop_replies and self.random.random() < self.drop_replies:
            return []
        return [reply]

    def _act(self, data: bytes, now_s: float) -> None:
        if data == ENTER_MOTOR_MODE:
            self.enabled = True
        elif data == EXIT_MOTOR_MODE:
            self.enabled = False
            self.command, self.last_command_s = _ZERO_COMMAND, None
        elif data == SET_ZERO_POSITION:
            if not self.enabled:
                self.zero_offset_rad = self._position_rad
        elif self.enabled:
            self.command = self.codec.unpack_cmd(data)
            self.last_command_s = now_s

    def _reply(self, now_s: float) -> Frame:
        reads = self.encoder_fault
        data = self.codec.pack_reply(
            self.motor_id,
            reads.get("position", self.position_rad),
            reads.get("velocity", self._velocity_rad_s),
            self.torque(now_s),
            length=self.reply_len,
            bus_voltage_v=self.bus_voltage_v,
            temperature_c=self.temperature_c,
            error_code=self.error_code,
        )
        return Frame(self.master_id, data)


@dataclass(frozen=True, slots=True)
class AxisOutput:
    """What an ODrive axis does now, for the plant (motor side, SI).

    ``mode`` is ``"idle"`` (no torque), ``"position"`` (targets position_rad, with velocity and torque
    feed-forwards), ``"velocity"`` (targets velocity_rad_s, torque feed-forward) or ``"torque"``.
    ``vel_gain`` is N m per rad/s, ``pos_gain`` 1/s (ODrive's (turn/s)/turn).
    """

    mode: str
    position_rad: float = 0.0
    velocity_rad_s: float = 0.0
    torque_nm: float = 0.0
    vel_gain: float = 0.0
    pos_gain: float = 0.0

    def torque_at(self, position_rad: float, velocity_rad_s: float) -> float:
        """The ODrive cascade without integrator: ``vel_cmd = pos_gain (p* - p) + v_ff`` (position mode),
        ``tau = vel_gain (vel_cmd - v) + tau_ff``; the torque itself in torque mode; 0 when idle."""
        if self.mode == "idle":
            return 0.0
        if self.mode == "torque":
            return self.torque_nm
        vel_cmd = self.velocity_rad_s
        if self.mode == "position":
            vel_cmd += self.pos_gain * (self.position_rad - position_rad)
        return self.vel_gain * (vel_cmd - velocity_rad_s) + self.torque_nm


class OdriveAxisModel:
    """One ODrive axis speaking CANSimple (``firmware`` "0.6" or "0.5").

    Injectable: ``axis_error`` (a nonzero value disarms: output is idle, closed loop is refused), the
    temperatures, ``bus_voltage_v``, ``bus_current_a``; for calibration ``phase_resistance_ohm`` (what the
    motor calibration measures: outside (0, ``phase_resistance_max_ohm``] it fails),
    ``motor_calibration_s`` and ``encoder_offset_calibration_s`` (how long each task runs; the real ones take
    a few seconds each), ``motor_calibrated`` / ``encoder_ready`` (start calibrated, as an axis whose
    calibration was saved). Gains start at ODrive's defaults (``vel_gain`` 1/6 N m/(turn/s), ``pos_gain`` 20
    (turn/s)/turn).
    """

    def __init__(
        self, node_id: int, firmware: str = "0.6", *, torque_constant_nm_a: float = 0.0827, cpr: int = 8192
    ):
        self.node_id = odrive._check_node(node_id)
        self.firmware = odrive._check_firmware(firmware)
        self.torque_constant_nm_a = torque_constant_nm_a  # for Get_Iq (ODrive: 8.27 / KV)
        self.cpr = cpr  # counts per turn, for 0.5 Set_Linear_Count
        self.axis_state = odrive.AXIS_STATE_IDLE
        self.axis_error = 0
        self.procedure_result = 0
        self.trajectory_done = 1
        self.control_mode = odrive.CONTROL_MODE_POSITION
        self.input_mode = odrive.INPUT_MODE_PASSTHROUGH
        self.input_pos_turns = 0.0
        self.input_vel_turn_s = 0.0
        self.input_torque_nm = 0.0
        self.pos_gain = 20.0  # (turn/s)/turn
        self.vel_gain = 1.0 / 6.0  # N m/(turn/s)
        self.vel_integrator_gain = 1.0 / 3.0  # N m/turn
        self.velocity_limit_turn_s = 2.0
        self.current_limit_a = 10.0
        self.fet_temperature_c = 30.0
        self.motor_temperature_c = math.nan  # no thermistor configured
        self.bus_voltage_v = 24.0
        self.bus_current_a = 0.0
        self.position_offset_turns = 0.0
        # calibration
        self.motor_calibration_s = 1.0
        self.encoder_offset_calibration_s = 2.0
        self.phase_resistance_ohm = 0.05
        # 0.5.6 motor.cpp measure_phase_resistance: the voltage it takes to drive calibration_current (10 A)
        # must stay within resistance_calib_max_voltage (2 V), else PHASE_RESISTANCE_OUT_OF_RANGE
        self.phase_resistance_max_ohm = 2.0 / 10.0
        self.motor_calibrated = True
        self.encoder_ready = True
        self.motor_error = 0  # 0.5: Get_Motor_Error (and the heartbeat's motor flag)
        self.encoder_error = 0  # 0.5: Get_Encoder_Error (and the heartbeat's encoder flag)
        self._tasks: list[int] = []  # calibration tasks still to run after the current one
        self._task_ends_s: float | None = None  # when the running task ends (None: none running)
        self._now_s = -math.inf  # the latest time seen
        self._pos_turns = 0.0
        self._vel_turn_s = 0.0
        self._torque_nm = 0.0
        #: what Get_Encoder_Estimates reports instead of the measurement (``{"position": rad, "velocity":
        #: rad/s}``, either; NaN and inf go as float32 does): a sensor fault
        self.encoder_fault: dict[str, float] = {}
        self._msgs = odrive._BY_NAME[firmware]
        self._handlers = {
            "Estop": self._estop,
            "Set_Axis_State": self._set_axis_state,
            "Set_Controller_Mode": self._set_controller_mode,
            "Set_Input_Pos": self._set_input_pos,
            "Set_Input_Vel": self._set_input_vel,
            "Set_Input_Torque": self._set_input_torque,
            "Set_Limits": self._set_limits,
            "Set_Pos_Gain": self._set_pos_gain,
            "Set_Vel_Gains": self._set_vel_gains,
            "Clear_Errors": self._clear_errors,
            "Set_Absolute_Position": self._set_absolute_position,
            "Set_Linear_Count": self._set_linear_count,
        }

    # -- plant side ---------------------------------------------------------------------------------
    def set_state(self, position_rad: float, velocity_rad_s: float, torque_nm: float = 0.0) -> None:
        """The plant's state on the motor side: encoder position/velocity and the torque produced."""
        self._pos_turns = position_rad / odrive.TURN_RAD
        self._vel_turn_s = velocity_rad_s / odrive.TURN_RAD
        self._torque_nm = torque_nm

    @property
    def armed(self) -> bool:
        return self.axis_state == odrive.AXIS_STATE_CLOSED_LOOP_CONTROL and not self.axis_error

    def output(self) -> AxisOutput:
        """What the axis does now (see :class:`AxisOutput`)."""
        modes = {
            odrive.CONTROL_MODE_POSITION: "position",
            odrive.CONTROL_MODE_VELOCITY: "velocity",
            odrive.CONTROL_MODE_TORQUE: "torque",
        }
        mode = modes.get(self.control_mode) if self.armed else None
        if mode is None:  # idle, disarmed, or voltage control (not modelled)
            return AxisOutput("idle")
        return AxisOutput(
            mode,
            position_rad=(self.input_pos_turns if mode == "position" else 0.0) * odrive.TURN_RAD,
            velocity_rad_s=(0.0 if mode == "torque" else self.input_vel_turn_s) * odrive.TURN_RAD,
            torque_nm=self.input_torque_nm,
            vel_gain=self.vel_gain / odrive.TURN_RAD,
            pos_gain=self.pos_gain,
        )

    # -- bus side -----------------------------------------------------------------------------------
    def heartbeat(self, now_s: float | None = None) -> Frame:
        """The cyclic Heartbeat frame of the firmware's layout (at ``now_s``: a calibration runs on)."""
        if now_s is not None:
            self.advance(now_s)
        return self._reply_frame(self._msgs["Heartbeat"])

    def handle(self, frame: Frame, now_s: float) -> list[Frame]:
        """Act on one received frame; RTR requests (and 0.5 zero-length data requests) get their reply."""
        if frame.arbitration_id >> 5 != self.node_id:
            return []
        self.advance(now_s)
        m = odrive.MESSAGES[self.firmware].get(frame.arbitration_id & odrive.CMD_ID_MASK)
        if m is None:
            return []
        requested = frame.is_remote or (self.firmware == "0.5" and not frame.data and m.length > 0)
        if m.sender == "axis":
            return [self._reply_frame(m)] if requested else []
        if frame.is_remote or len(frame.data) != m.length:
            return []
        handler = self._handlers.get(m.name)
        if handler is not None:
            handler(m.unpack(frame.data))
        return []

    def _reply_frame(self, m: odrive.OdriveMessage) -> Frame:
        return Frame(odrive.arbitration_id(self.node_id, m.cmd_id), m.pack(*self._reply_values(m.name)))

    def _reply_values(self, name: str) -> tuple:
        pos = self._pos_turns - self.position_offset_turns
        iq = self._torque_nm / self.torque_constant_nm_a
        if name == "Heartbeat" and self.firmware == "0.5":  # bytes 5, 6: the motor's, encoder's error flag
            flags = (int(self.motor_error != 0), int(self.encoder_error != 0))
            return (self.axis_error, self.axis_state, *flags, (self.trajectory_done & 1) << 7)
        values = {
            "Heartbeat": (self.axis_error, self.axis_state, self.procedure_result, self.trajectory_done & 1),
            "Get_Version": (2, 4, 4, 58, 0, 6, 10, 0),
            "Get_Error": (self.axis_error, self.axis_error),
            "Get_Encoder_Estimates": self._estimates(pos),
            "Get_Iq": (iq, iq),
            "Get_Temperature": (self.fet_temperature_c, self.motor_temperature_c),
            "Get_Bus_Voltage_Current": (self.bus_voltage_v, self.bus_current_a),
            "Get_Torques": (self.input_torque_nm, self._torque_nm),
            "Get_Powers": (
                self.bus_voltage_v * self.bus_current_a,
                self._torque_nm * self._vel_turn_s * odrive.TURN_RAD,
            ),
            "Get_Encoder_Count": (round(pos * self.cpr), round(pos * self.cpr) % self.cpr),
            "Get_Sensorless_Estimates": (pos, self._vel_turn_s),
            "Get_Motor_Error": (self.motor_error,),
            "Get_Encoder_Error": (self.encoder_error,),
        }
        return values.get(name, (0,))  # Get_Sensorless/Controller_Error (0.5): no fault

    def _estimates(self, pos_turns: float) -> tuple[float, float]:
        """Get_Encoder_Estimates' (position, velocity) in turns: the measurement, or the encoder fault's."""
        fault, turn = self.encoder_fault, odrive.TURN_RAD
        return (fault["position"] / turn if "position" in fault else pos_turns,
                fault["velocity"] / turn if "velocity" in fault else self._vel_turn_s)

    def _estop(self, v: Mapping) -> None:
        self._cancel(3)  # DISARMED
        self.axis_error |= odrive.ESTOP_REQUESTED[self.firmware]
        self.axis_state = odrive.AXIS_STATE_IDLE

    def _set_axis_state(self, v: Mapping) -> None:
        requested = v["axis_requested_state"]
        self._cancel(odrive.PROCEDURE_RESULT_CANCELLED)  # a new request ends a running calibration
        tasks = _CALIBRATION_TASKS.get(requested)
        if tasks is not None:
            if not self.axis_error:  # an axis with an error stays IDLE with it
                self._tasks = list(tasks)
                self.procedure_result = odrive.PROCEDURE_RESULT_BUSY if self.firmware == "0.6" else 0
                self._begin(self._tasks.pop(0), self._now_s)
            return
        if requested == odrive.AXIS_STATE_CLOSED_LOOP_CONTROL and not (self.motor_calibrated
                                                                       and self.encoder_ready):
            self._invalid_state(14)  # 0.6 NOT_CALIBRATED
            return
        closed_loop_ok = requested == odrive.AXIS_STATE_CLOSED_LOOP_CONTROL and not self.axis_error
        if closed_loop_ok or requested == odrive.AXIS_STATE_IDLE:  # other states: not modelled
            self.axis_state = requested

    # -- calibration --------------------------------------------------------------------------------
    def advance(self, now_s: float) -> None:
        """Run the calibration to ``now_s``: each task ends its time after it began (the next begins then);
        the last, or a failed one, leaves the axis IDLE."""
        self._now_s = max(self._now_s, now_s)
        while self._task_ends_s is not None and self._now_s >= self._task_ends_s:
            ended, self._task_ends_s = self._task_ends_s, None
            if not self._finish(self.axis_state):
                return
            if self._tasks:
                self._begin(self._tasks.pop(0), ended)
            else:
                self.axis_state = odrive.AXIS_STATE_IDLE
                self.procedure_result = odrive.PROCEDURE_RESULT_SUCCESS

    def _begin(self, state: int, at_s: float) -> None:
        if state == odrive.AXIS_STATE_MOTOR_CALIBRATION:
            self.motor_calibrated, duration = False, self.motor_calibration_s
        elif not self.motor_calibrated:  # an encoder calibration needs a calibrated motor
            self._invalid_state(odrive.PROCEDURE_RESULT_INVALID_STATE)
            return
        else:
            self.encoder_ready, duration = False, self.encoder_offset_calibration_s
        self.axis_state, self._task_ends_s = state, at_s + duration

    def _finish(self, state: int) -> bool:
        """The outcome of the calibration task ``state`` that just ended; False: failed (now IDLE)."""
        if state == odrive.AXIS_STATE_MOTOR_CALIBRATION:
            if not 0.0 < self.phase_resistance_ohm <= self.phase_resistance_max_ohm:  # NaN too: a phase open
                self._tasks = []
                self.axis_state = odrive.AXIS_STATE_IDLE
                if self.firmware == "0.6":
                    self.procedure_result = odrive.PROCEDURE_RESULT_PHASE_RESISTANCE_OUT_OF_RANGE
                    self.axis_error |= odrive.CALIBRATION_ERROR_06
                else:
                    self.motor_error |= odrive.MOTOR_ERROR_PHASE_RESISTANCE_OUT_OF_RANGE_05
                return False
            self.motor_calibrated = True
        else:
            self.encoder_ready = True
        return True

    def _cancel(self, result: int) -> None:
        if self._task_ends_s is None:
            return
        self._task_ends_s, self._tasks = None, []
        self.axis_state = odrive.AXIS_STATE_IDLE
        if self.firmware == "0.6":
            self.procedure_result = result

    def _invalid_state(self, result_06: int) -> None:
        """A state the axis may not enter yet: it stays (goes) IDLE; 0.6 says why in procedure_result, 0.5
        sets AXIS_ERROR_INVALID_STATE."""
        self._tasks, self._task_ends_s = [], None
        self.axis_state = odrive.AXIS_STATE_IDLE
        if self.firmware == "0.6":
            self.procedure_result = result_06
        else:
            self.axis_error |= 0x1

    def _set_controller_mode(self, v: Mapping) -> None:
        self.control_mode, self.input_mode = v["control_mode"], v["input_mode"]

    def _set_input_pos(self, v: Mapping) -> None:
        self.input_pos_turns = v["input_pos"]
        self.input_vel_turn_s = v["vel_ff"] * 0.001
        self.input_torque_nm = v["torque_ff"] * 0.001

    def _set_input_vel(self, v: Mapping) -> None:
        self.input_vel_turn_s, self.input_torque_nm = v["input_vel"], v["input_torque_ff"]

    def _set_input_torque(self, v: Mapping) -> None:
        self.input_torque_nm = v["input_torque"]

    def _set_limits(self, v: Mapping) -> None:
        self.velocity_limit_turn_s, self.current_limit_a = v["velocity_limit"], v["current_limit"]

    def _set_pos_gain(self, v: Mapping) -> None:
        self.pos_gain = v["pos_gain"]

    def _set_vel_gains(self, v: Mapping) -> None:
        self.vel_gain, self.vel_integrator_gain = v["vel_gain"], v["vel_integrator_gain"]

    def _clear_errors(self, v: Mapping) -> None:
        self.axis_error = self.motor_error = self.encoder_error = 0

    def _set_absolute_position(self, v: Mapping) -> None:
        self.position_offset_turns = self._pos_turns - v["position"]

    def _set_linear_count(self, v: Mapping) -> None:
        self.position_offset_turns = self._pos_turns - v["position"] / self.cpr


class SensorBoardModel:
    """The sensor board: answers SYNC (a data frame of DLC 0 on ``sync_id``) with the frames of the values
    given to :meth:`set_values` -- what its encoders read (sensors.CHANNELS: the boom's angles in rad, the
    springs in m; hardware_bridge.emulator makes the angles from the plant's planar boom)."""

    def __init__(
        self, base_id: int = DEFAULT_BASE_ID, sync_id: int = DEFAULT_SYNC_ID, *, with_pitch: bool = True
    ):
        self.board = SensorBoard(base_id, sync_id, with_pitch=with_pitch)
        self.positions = dict.fromkeys(self.board.channels, 0.0)
        self.velocities = dict.fromkeys(self.board.channels, 0.0)

    def set_values(
        self, positions: Mapping[str, float], velocities: Mapping[str, float] | None = None
    ) -> None:
        """Update channel readings (rad or m) and rates; channels not named keep their values."""
        for name, table in (("positions", positions), ("velocities", velocities or {})):
            unknown = set(table) - set(self.board.channels)
            if unknown:
                raise ValueError(f"sensor board {name}: unknown channels {sorted(unknown)} (the board's: "
                                 f"{', '.join(self.board.channels)})")
        self.positions.update(positions)
        self.velocities.update(velocities or {})

    def handle(self, frame: Frame) -> list[Frame]:
        if frame.arbitration_id != self.board.sync_id or frame.is_remote or frame.data:
            return []
        return self.board.encode(self.positions, self.velocities)
