# /walker/state: the seed-1 model state relative to the stance foot, one per sensor sample (state_estimator).
# p_p is the pendulum mass, p_a the swing mass (seed 1, Fig. 2); x forward, z up.

builtin_interfaces/Time stamp   # the stamp of the /joint_states sample it was computed from
bool stance_left                # the stance leg: the front foot in double support
float64 x_p_m                   # pendulum mass over the stance foot, m
float64 z_p_m
float64 dx_p_mps                # its velocity, m/s
float64 dz_p_mps
float64 x_a_m                   # swing mass over the stance foot, m
float64 z_a_m
float64 dx_a_mps                # its velocity, m/s
float64 dz_a_mps
float64 stance_foot_x_m         # the stance foot in the world (the boom's x), m
float64 rear_foot_x_m           # the other foot, m
float64 stance_spring_m         # spring compressions, m
float64 rear_spring_m
bool contact_left               # feet on the ground (spring hysteresis)
bool contact_right
float64 grf_stance_x_n          # the floor's force on the stance foot, world x forward / z up, N
float64 grf_stance_z_n          #   (seed 2 App. A.5: from the spring and the hip torque; 0 in the air)
float64 grf_rear_x_n            # and on the other foot, N
float64 grf_rear_z_n
float64 hip_z_m                 # hip height over the floor (the boom's boom_z), m
