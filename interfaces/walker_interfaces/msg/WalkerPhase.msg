# /walker/phase: the gait phase and the event that entered it, one per sample (phase_detector).

uint8 PHASE_DS=0                # double support
uint8 PHASE_SS_I=1              # single support, lift-off to midstance
uint8 PHASE_SS_II=2             # midstance to the motion-fix event
uint8 PHASE_SS_III=3            # motion fix to touchdown

uint8 EVENT_NONE=0
uint8 EVENT_LIFT_OFF=1          # seed 1 Table II event i
uint8 EVENT_MIDSTANCE=2         # ii
uint8 EVENT_MOTION_FIX=3        # iii
uint8 EVENT_TOUCHDOWN=4         # iv

uint8 CONTACT_NONE=0            # seed 2 (A.9), (A.10)
uint8 CONTACT_SLIP=1            # |F_x| >= mu F_z
uint8 CONTACT_EARLY_LIFTOFF=2   # F_z <= 0 before lift-off
uint8 CONTACT_FALL=3

builtin_interfaces/Time stamp   # the stamp of the sample it was computed from
uint8 phase
uint8 event                     # the event of this sample, EVENT_NONE if none
uint32 step_index
float64 time_in_phase_s         # s
uint8 contact_event             # CONTACT_*
bool contact_event_left         # the leg it names (with contact_event != CONTACT_NONE)
