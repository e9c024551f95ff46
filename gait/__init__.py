"""Seed 1's math, ROS-free: parameters, kinematics, the constrained swing trajectory, the conserved
energy, the kick law, the phase logic and the paper's two-mass simulator. Imports numpy and the standard
library only (PyYAML lazily, to read parameter files), and numba for the two-mass simulator's compiled
sample loop (gait/twomass_kernel.py)."""
