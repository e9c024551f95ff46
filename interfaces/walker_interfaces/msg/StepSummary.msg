# /walker/steps: one per step, from one touchdown to the next.

builtin_interfaces/Time stamp   # the touchdown that started the step
uint32 index                    # /walker/phase's step_index (the start-up plan is step 0)
float64 midstance_speed_mps     # torso speed when the pendulum crosses the stance foot, m/s (NaN: none)
float64 target_speed_mps        # the planned target, m/s
float64 stride_m                # step length, m (NaN: first step)
float64 period_s                # s
float64 energy_ds_j             # the controlled energy (12) at each phase's start, J
float64 energy_ss_i_j
float64 energy_ss_ii_j
float64 energy_ss_iii_j
float64 kick_work_j             # what the double support added, J
float64 stance_foot_x_m         # m
float64 terrain_height_m        # the ground under the stance foot, m
