"""Finite-element models of the BHA trunk (pure numpy/scipy, no ROS).

`paper`: the seed paper's planar model (Behl et al. 2012). `full`: 3-D, pressure-driven,
geometrically nonlinear. Both implement `ArmModel` (see interface.py) and are built from a
config file with `build_model(path)`.
"""
