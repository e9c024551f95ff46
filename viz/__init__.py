"""Seeing the robot: ``/walker/markers`` (viz.node, drawn by viz.scene) and the Foxglove and PlotJuggler
layouts (viz/*.json, viz/*.xml). The trial video is sim_bridge.video's (it replays into the MuJoCo model)."""
