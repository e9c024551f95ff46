# /walker/plan: one step's holonomic constraint p_a = C_a p_p + B_a (seed 1 eq 10) per swing phase, and the
# kick's target (seed 1 eq 14), planned at touchdown (energy_planner). Reliable, transient local.
# c<k>_<row><col> is C_a of swing phase k (1 = SS I, 2 = SS II, 3 = SS III), b<k>_<x|z> its B_a (m).

uint8 MODE_WALK=0               # a step of the gait
uint8 MODE_LAST_STEP=1          # the stop step (seed 2 App. B): it ends standing
uint8 MODE_STAND=2              # standing in double support
uint8 MODE_START=3              # the first step from standing

builtin_interfaces/Time stamp   # the stamp of the sample it was planned from
uint32 step_index
bool stance_left
float64 target_speed_mps        # midstance speed aimed at, m/s
float64 target_energy_j         # the controlled energy (12) of that midstance state, J
float64 support_length_m        # stance leg length, m
float64 theta_iii_rad           # the lean of event iii, rad
float64 c1_xx
float64 c1_xz
float64 c1_zx
float64 c1_zz
float64 b1_x
float64 b1_z
float64 c2_xx
float64 c2_xz
float64 c2_zx
float64 c2_zz
float64 b2_x
float64 b2_z
float64 c3_xx
float64 c3_xz
float64 c3_zx
float64 c3_zz
float64 b3_x
float64 b3_z
uint8 mode                      # MODE_*
float64 liftoff_lean_rad        # lift-off at minus this lean, rad (0: the phase detector's own rule)
float64 stride_m                # the step length planned, m
float64 rise_m                  # the landing point's height over the stance foot (stairs), m
float64 stance_lf_start_m       # the stance leg's forced displacement l_f at the plan, m
float64 stance_lf_end_m         # and from midstance on, m
