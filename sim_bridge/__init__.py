"""MuJoCo simulation of the boom-constrained planar biped (MJCF model in ``model/``)."""
