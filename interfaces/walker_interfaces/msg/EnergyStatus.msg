# /walker/energy: the energies of seed 1 eq (14) and the kick of eq (15), one per sample (kick_controller).

builtin_interfaces/Time stamp   # the stamp of the sample it was computed from
uint32 step_index
float64 energy_j                # the controlled energy E (12a-12d, A5), J
float64 target_energy_j         # its target, J
float64 energy_error_j          # E_err (14), J
float64 kick_rate_mps           # the kick's rate dl_f/dt (15), m/s
float64 kick_displacement_m     # the forced spring displacement l_f, m
