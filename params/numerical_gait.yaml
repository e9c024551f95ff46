# Seed-1 Table IV events and the numerical-simulation kick gain.
/**:
  ros__parameters:
    la_ii_m: 0.0
    ha_ii_m: 0.090
    ha_iii_m: 0.0122
    la_iv_m: 0.30
    condition: condition_2
    condition1_bz_m: 0.03     # ellipse-centre height when condition_1 is chosen (errata E6)
    target_speed_mps: 0.2
    kp: 20.0                  # (m/s)/J; the paper's 5e-5 per Euler step reads 0.5 (errata E7): too weak for our DS
    ki: 0.0
    kd: 0.0
    kick_rate_max_mps: 2.0
    lf_max_m: 0.08
    energy_offset_j: 0.0
    midstance_compression: true
