# Seed-1 Table IV: the two-mass numerical simulation of §4.1 / App. A (swing mass at the foot).
/**:
  ros__parameters:
    m_p_kg: 10.0
    m_a_kg: 1.0
    l0_m: 0.5
    g_mps2: 9.81
    k0_npm: 10000.0
    c0_nspm: 500.0
    leg_com_at_l0_m: 0.25     # unused: the swing mass sits at the foot
    leg_com_length_ratio: 0.5
    leg_min_m: 0.30
    leg_max_m: 0.60
    swing_mass_at_foot: true
