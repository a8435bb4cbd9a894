"""The `full` model: 3-D, pressure-driven, geometrically nonlinear FE model of the arm.

Build it from a config file with `bha_ros.model.build.build_model("config/arm.yaml")`, or
from Python with `FullArmModel(params)` (see params.FullParams.scaled for variants).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace

from bha_ros.config_file import Section
from bha_ros.errors import BhaError
from bha_ros.model.full.config import params_from_config
from bha_ros.model.full.model import FullArmModel
from bha_ros.model.full.newton import ConvergenceError
from bha_ros.model.full.params import FullParams

__all__ = ["ConvergenceError", "FullArmModel", "FullParams", "from_config", "params_from_config"]


def from_config(root: Section, *, gravity: bool | None = None, elements_per_bellows: int | None = None,
                dt_s: float | None = None, mass: str | None = None, pressure_pa: float | None = None,
                flow_velocity_m_s: float | Sequence[float] | None = None,
                scale: Mapping[str, float] | None = None, integrator: str | None = None,
                error_tolerance_m: float | None = None) -> FullArmModel:
    """Build the `full` model from a config's root section.

    Overrides (None keeps the config's value): gravity (False switches it off),
    elements_per_bellows, dt_s, flow_velocity_m_s (one value for all six bellows or six
    values), scale (factors for FullParams.scaled, e.g. {"axial_stiffness": 1.2}), mass
    ("lumped" or "consistent"), integrator ("hht" or "adaptive") and its error_tolerance_m.
    pressure_pa is refused: this model takes its six pressures
    with every solve.

    Raises:
        ConfigError: the file is not valid. BhaError: an override is not allowed.
    """
    params = params_from_config(root)
    if pressure_pa is not None:
        raise BhaError("the full model takes six bellows pressures with each solve "
                       "(e.g. --pressures-bar), not one configured pressure")
    changes: dict = {}
    if elements_per_bellows is not None:
        changes["elements_per_bellows"] = int(elements_per_bellows)
    if dt_s is not None:
        changes["dt_s"] = float(dt_s)
    if mass is not None:
        changes["mass_matrix"] = mass
    if integrator is not None:
        changes["integrator"] = integrator
    if error_tolerance_m is not None:
        changes["error_tolerance_m"] = float(error_tolerance_m)
    if flow_velocity_m_s is not None:
        flow = [flow_velocity_m_s] * 6 if isinstance(flow_velocity_m_s, (int, float)) else list(flow_velocity_m_s)
        changes["flow_velocity_m_s"] = tuple(float(v) for v in flow)
    if changes:
        params = replace(params, **changes)
    if scale:
        params = params.scaled(**scale)
    return FullArmModel(params, gravity=True if gravity is None else bool(gravity))
