"""Domain randomisation: the plant's estimated parameters drawn around the config's values.

Which parameters and how far: those of docs/sensitivity.md that move the tip or the first
natural frequency (config/arm.yaml marks them "estimate"), each multiplied by a factor drawn
uniformly from 1 - spread .. 1 + spread, spread 10 % by default (the change that table
measures: up to 18 mm of tip shift and 10 % of f1 each). The ones the table shows to do
nothing (poisson_ratio, plates.radius, the end effector's gyration radii) are left alone.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.model.full.params import FullParams, scale_value

# config key (docs/sensitivity.md) -> FullParams attribute(s) it sets
RANDOMISED = {
    "bellows.offset": "bellows_offset_m",
    "bellows.axial_stiffness": "axial_stiffness_n_m",
    "bellows.effective_area": "effective_area_m2",
    "plates.mass": "plate_mass_kg",
    "end_effector.mass": "end_effector",  # both bodies' masses, one factor
}
DEFAULT_SPREAD = 0.10


def check_spread(spread: float) -> float:
    """`spread` if usable (0 <= spread < 1, the relative half-width of the factors)."""
    value = float(spread)
    if not (math.isfinite(value) and 0.0 <= value < 1.0):
        raise BhaError(f"randomisation spread = {spread!r}: must be a fraction 0 <= spread < 1 (0.1 = +-10 %)")
    return value


def randomised(params: FullParams, rng: np.random.Generator,
               spread: float = DEFAULT_SPREAD) -> tuple[FullParams, dict[str, float]]:
    """A copy of `params` with every parameter of RANDOMISED scaled by its own factor in
    1 +- spread; and the factors drawn, by config key."""
    s = check_spread(spread)
    factors = {key: float(rng.uniform(1.0 - s, 1.0 + s)) for key in RANDOMISED}
    changes: dict = {}
    for key, attr in RANDOMISED.items():
        value = getattr(params, attr)
        f = factors[key]
        changes[attr] = scale_value(value, f)
    return replace(params, **changes), factors
