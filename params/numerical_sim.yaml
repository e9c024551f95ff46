# Seed-1 §4.1 numerical simulation settings.
/**:
  ros__parameters:
    dt_s: 0.0001
    duration_s: 10.0
    fall_height_m: 0.25
