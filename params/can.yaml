# The CAN hardware bridge (hardware_bridge/config.py validates this file; a wrong value names the joint and key).
#   ros2 run intermittent_walker hardware_bridge --ros-args -p can_config:=params/can.yaml
#
# Three classic-CAN buses at 1 Mbit/s, one per leg and one for the sensor board (boom and spring encoders),
# so the bridge can run at 1 kHz: a leg's cycle is an MIT command + reply (8 bytes each) and an ODrive
# Set_Input_Pos (8 bytes) + an RTR request (0 bytes) + its reply (8 bytes): 595 worst-case bits, 30 % of the bus
# at 500 Hz, 60 % at 1 kHz; the board's SYNC + 4 frames is 595 bits too. All four motors on one bus would be
# 1190 bits per cycle: 60 % at 500 Hz, beyond the bus at 1 kHz. `walker can bus-load` prints the figures.
buses:
  can0: {interface: socketcan, channel: can0, bitrate: 1000000}   # left leg
  can1: {interface: socketcan, channel: can1, bitrate: 1000000}   # right leg
  can2: {interface: socketcan, channel: can2, bitrate: 1000000}   # sensor board

joints:
  # Hips: CubeMars AK80-9 in MIT mode, output-side angles (the 9:1 gear is inside the motor), torque mode.
  # The MIT frame's ranges are the model's (hardware_bridge/protocols/mit.py MIT_MODELS: AK80-9 P +-12.5 rad,
  # V +-50 rad/s, T +-18 N*m, kp 0..500, kd 0..5; 8-byte replies) unless `firmware` names one of its firmwares
  # with other ranges (hardware_bridge/config.py MIT_FIRMWARES, e.g. `firmware: v1.1`: V +-22.5, 6-byte
  # replies) or the keys p_max, v_max, t_max, kp_max, kd_max override them (0 or absent: not overridden).
  # reply_length: 6 (Katz mbed, older CubeMars), 7 (Katz STM32, + bus voltage), 8 (CubeMars AK, + temperature
  # and error code), 0 (the model's or firmware's, else any). A motor whose replies contradict this (another
  # length; a velocity that is not the rate of change of its position) cannot be armed.
  left_hip:
    bus: can0
    motor_id: 1
    protocol: mit
    model: AK80-9
    mode: torque
    transmission: rotary
    direction: 1
    gear_ratio: 1.0
    zero_offset_rad: 0.0      # `walker can zero left_hip --write` at the calibration pose writes it here
    position_min: -1.2        # rad, the hip's mechanical stops (the MJCF joint range)
    position_max: 1.2
    velocity_max: 20.0        # rad/s
    effort_max: 18.0          # N*m, AK80-9 peak
    hold_kp: 20.0             # N*m/rad while armed before the first command
    damping_kd: 1.0           # N*m*s/rad
  right_hip:
    bus: can1
    motor_id: 2
    protocol: mit
    model: AK80-9
    mode: torque
    transmission: rotary
    direction: -1             # mirror-mounted
    gear_ratio: 1.0
    zero_offset_rad: 0.0
    position_min: -1.2
    position_max: 1.2
    velocity_max: 20.0
    effort_max: 18.0
    hold_kp: 20.0
    damping_kd: 1.0
  # Legs: ODrive (CANSimple 0.6) driving a ball screw, 20 mm lead -> 0.02 / (2 pi) m per motor rad; the joint
  # value is the spring base displacement l_f (m, + extends the leg), position mode (the ODrive's loop holds it).
  # The swing leg retracts at up to 2.0 m/s in the MuJoCo trials (0.5 m/s target): 100 rev/s of the screw.
  left_leg:
    bus: can0
    motor_id: 3
    protocol: odrive
    firmware: "0.6"
    mode: position
    transmission: linear
    direction: 1
    m_per_rad: 0.0031830989   # 0.020 m / (2 pi)
    zero_offset_rad: 0.0
    position_min: -0.155      # m, the screw's stroke (the MJCF joint range)
    position_max: 0.045
    velocity_max: 2.5         # m/s
    effort_max: 1000.0        # N
    damping_kd: 500.0         # N*s/m
    odrive_vel_gain: 0.1667   # N*m/(turn/s), the drive's own (ODrive's default): damping overwrites it, arm restores it
    odrive_vel_integrator_gain: 0.3333  # N*m/turn
  right_leg:
    bus: can1
    motor_id: 4
    protocol: odrive
    firmware: "0.6"
    mode: position
    transmission: linear
    direction: -1             # mirror-mounted screw
    m_per_rad: 0.0031830989
    zero_offset_rad: 0.0
    position_min: -0.155
    position_max: 0.045
    velocity_max: 2.5
    effort_max: 1000.0
    damping_kd: 500.0
    odrive_vel_gain: 0.1667
    odrive_vel_integrator_gain: 0.3333

sensors:
  bus: can2                   # the boom's angle encoders and the spring encoders; answers a SYNC each period
  base_id: 0x100
  sync_id: 0x080
  # The radial boom (gait/boom.py, docs/hardware.md "Boom"): the board sends the encoders' angles (yaw about the
  # post, elevation of the arm, the torso's pitch); the bridge makes boom_x = R psi, boom_z = H + R sin(theta),
  # boom_pitch from them, each encoder reading zero + sign * angle. `walker can calibrate boom --write` measures
  # these from three poses and writes them here.
  boom:
    radius_m: 1.8             # m, R: pivot (where the yaw and elevation axes cross) to the hip point
    pivot_height_m: 0.47      # m, H: the pivot above the floor (the hip's height with the arm level)
    yaw_zero: 0.0             # rad, the yaw encoder at boom_x = 0
    elevation_zero: 0.0       # rad, the elevation encoder with the arm level
    torso_zero: 0.0           # rad, the torso-pitch encoder with the torso level
    yaw_sign: 1               # +1: the yaw encoder counts up as the robot walks forward (+x); -1: down
    elevation_sign: 1         # +1: the elevation encoder counts up as the hip rises; -1: down
    torso_sign: 1             # +1: the torso encoder counts up with boom_pitch (pitch about +y); -1: down

safety:
  watchdog_periods: 2         # periods without a new command -> damping (every joint)
  damping_s: 2.0              # s of damping, then disabled
  arm_ramp_s: 1.0             # s: commands blended in from the measured position after arm
  stale_reply_periods: 10     # a motor silent this long is a fault
  limit_margin: 0.05          # rad or m beyond a position limit -> fault
  temperature_max_c: 80.0
  require_sensors: true
  command_margin: 0.25        # a command beyond a limit by more than 25 % of its range is refused (else clamped)

# What `walker trial --robot can` checks before it arms (hardware_bridge/preflight.py), besides the buses being
# up at their bit rate, every motor and the sensor board answering and no motor reporting an error.
preflight:
  temperature_max_c: 60.0     # a motor this hot refuses the trial (the fault limit above is 80)
  harness:                    # the robot hanging in its harness, feet apart (the MJCF's "ready" keyframe)
    left_hip: {position: 0.318, tolerance: 0.2}    # rad
    right_hip: {position: -0.318, tolerance: 0.2}
    left_leg: {position: 0.0, tolerance: 0.01}     # m: the screws at their zero
    right_leg: {position: 0.0, tolerance: 0.01}
