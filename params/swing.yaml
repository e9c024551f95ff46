# The swing leg's servo (gait.controller.SwingCore; gait.params.SwingParams). SI units.
/**:
  ros__parameters:
    hip_kp_nm_per_rad: 150.0      # swing hip stiffness on the IK of the constraint (10)
    hip_kd_nms_per_rad: 4.0       # damping: ~0.7 of critical for the 0.05 kg*m^2 leg
    gravity_compensation: 1.0     # the swing leg's weight torque fed forward
    stance_hip_compensation: 1.0  # stance hip = -swing hip torque: the boom takes no net reaction
    hip_torque_max_nm: 18.0       # the hip motors' limit
    ss_assist_torque_nm: 8.0      # E18: a push backward before midstance is answered by the stance hip
    ss_floor_fraction: 0.5        # ... when the pendulum would reach midstance below half the target speed
    ss_assist_band_j: 0.1         # full torque this far below that floor
    liftoff_blend_s: 0.01         # E19: the swing leg's length target blends from the measured length at lift-off
    stairs_energy_gain_nm_per_j: 30.0  # E21: on stairs the stance hip trims the energy in step with the leg's transition
    stairs_trim_max_nm: 8.0       # ... by at most this at midstance, from 0 at lift-off (10 slid the foot)
