# /walker/trial_info: a trial's metadata, reliable and transient local, also in the bag's custom data.

string robot                    # sim, can-emulated, can
float64 target_speed_mps
string mode                     # e.g. "separate lockstep"
string package_version
string git_revision
string start_time               # ISO 8601
string details_json             # the schedule, the pushes and every parameter, as JSON
