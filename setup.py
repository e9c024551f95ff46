from setuptools import setup  # colcon builds setup.py packages; the configuration is in pyproject.toml

setup()
