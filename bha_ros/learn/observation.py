"""The observation vector: which fields, in which order, from the sensors or from the truth.

Both sources give the same fields (so a policy trained on one can be run on the other):

    pot_lengths_m (6)   bellows lengths, m: calibrated pot reading | true lengths
    pressures (6)       bellows pressures / max_pressure: read-back | valve output
    tip_m (3)           tip position, m, base frame: the estimator's | the plant's
    target_m (3)        the task's target now, m
    error_m (3)         target_m - tip_m
    setpoint (6)        the set-point in force / max_pressure (what the policy last sent
                        and the gateway accepted)

27 values, float32. A policy file names the layout it expects (`LAYOUT`, `source`).
"""
from __future__ import annotations

import numpy as np
from gymnasium import spaces

from bha_ros.errors import BhaError
from bha_ros.sensed_arm import ArmReading

SOURCES = ("sensors", "truth")
FIELDS: tuple[tuple[str, int], ...] = (
    ("pot_lengths_m", 6), ("pressures", 6), ("tip_m", 3), ("target_m", 3), ("error_m", 3), ("setpoint", 6))
SIZE = sum(n for _, n in FIELDS)
# The layout's name as a policy file stores it: fields and sizes in order.
LAYOUT = ",".join(f"{name}:{n}" for name, n in FIELDS)

# Bounds: lengths within 0..0.5 m (rest 0.1 m; a pot reads its ADC's whole range within
# -0.1..1.6 m), pressures -0.5..1.5 of max (read-back noise and rounding), positions within
# 1 m of the base (the arm is 0.2 m long).
_LOW = {"pot_lengths_m": -0.5, "pressures": -0.5, "tip_m": -1.0, "target_m": -1.0, "error_m": -2.0, "setpoint": 0.0}
_HIGH = {"pot_lengths_m": 2.0, "pressures": 1.5, "tip_m": 1.0, "target_m": 1.0, "error_m": 2.0, "setpoint": 1.0}


def check_source(source: str) -> str:
    if source not in SOURCES:
        raise BhaError(f"observation source {source!r}: allowed {', '.join(SOURCES)}")
    return source


def space() -> spaces.Box:
    """The observation space of one arm."""
    low = np.concatenate([np.full(n, _LOW[name]) for name, n in FIELDS]).astype(np.float32)
    high = np.concatenate([np.full(n, _HIGH[name]) for name, n in FIELDS]).astype(np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def observe(reading: ArmReading, target_m: np.ndarray, source: str, max_pressure_pa: float) -> np.ndarray:
    """The observation (SIZE,) float32 (within `space()`: the plant's own bounds on strain
    stop a step long before a length or the tip could leave it)."""
    if source == "truth":
        return assemble(reading.lengths_m, reading.pressures_pa, reading.tip_m, target_m, reading.setpoint_pa,
                        max_pressure_pa)
    return assemble(reading.pot_lengths_m, reading.readback_pa, reading.estimated_tip_m, target_m,
                    reading.setpoint_pa, max_pressure_pa)


def assemble(lengths_m: np.ndarray, pressures_pa: np.ndarray, tip_m: np.ndarray, target_m: np.ndarray,
             setpoint_pa: np.ndarray, max_pressure_pa: float) -> np.ndarray:
    """The observation (SIZE,) float32 from its parts (FIELDS; lengths m, pressures and the
    set-point in Pa, positions m in the base frame): what a node that runs a policy builds
    from its topics."""
    tip = np.asarray(tip_m, dtype=float)
    target = np.asarray(target_m, dtype=float)
    obs = np.concatenate([lengths_m, np.asarray(pressures_pa, dtype=float) / max_pressure_pa, tip, target,
                          target - tip, np.asarray(setpoint_pa, dtype=float) / max_pressure_pa])
    return obs.astype(np.float32)
