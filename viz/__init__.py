"""Seeing the robot: ``/walker/markers`` (viz.node, drawn by viz.scene), the trial video (viz.video) and the
Foxglove and PlotJuggler layouts (viz/*.json, viz/*.xml)."""
