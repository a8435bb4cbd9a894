"""The paper model's config loader: config/paper.yaml (or a file of its form) to a
PaperModel, with the CLI's overrides."""
from __future__ import annotations

import math

import numpy as np

from bha_ros.config_file import Section
from bha_ros.errors import BhaError
from bha_ros.model.paper import PaperModel, PaperParameters
from bha_ros.model.planar import MASS_MATRICES
from bha_ros.names import BELLOWS_NAMES


def from_config(root: Section, *, elements_per_bellows: int | None = None, mass: str | None = None,
                pressure_pa: float | None = None, flow_velocity_m_s: float | None = None,
                dt_s: float | None = None, gravity: bool | None = None) -> PaperModel:
    """Build the paper model from a config file's root section (see config/paper.yaml).

    Overrides (None keeps the file's value): `elements_per_bellows`; `mass` "lumped" or
    "consistent"; `pressure_pa` and `flow_velocity_m_s` replace every bellows' value;
    `dt_s`. `gravity`: the paper model has none, so only None or False are accepted.

    Raises:
        ConfigError: a key is missing, unknown, mistyped or out of range.
        BhaError: an override is out of range.
    """
    if gravity:
        raise BhaError("the paper model has no gravity (the seed paper's equations have none); "
                       "use the full model for gravity")
    n = len(BELLOWS_NAMES)
    bellows = root.section("bellows")
    youngs = bellows.quantity("youngs_modulus", "Pa", minimum=0.0, exclusive_minimum=True)
    inertia = bellows.quantity("second_moment_of_area", "m^4", minimum=0.0, exclusive_minimum=True)
    radius = bellows.quantity("mean_radius", "m", minimum=0.0, exclusive_minimum=True)
    mass_per_length = bellows.quantity("mass_per_length", "kg/m", minimum=0.0, exclusive_minimum=True)
    length = bellows.quantity("length", "m", minimum=0.0, exclusive_minimum=True)
    flow_area = bellows.quantity("flow_area", "m^2", minimum=0.0)
    bellows.finish()
    fluid_density = root.quantity("fluid_density", "kg/m^3", minimum=0.0)
    pressures = root.quantity("pressures", "Pa", minimum=0.0, length=n)
    flows = root.quantity("flow_velocities", "m/s", minimum=0.0, length=n)
    plate_forces = root.quantity("plate_forces", "N", length=2)
    mesh = root.section("mesh")
    elements = mesh.integer("elements_per_bellows", minimum=1, maximum=200)
    mass_kind = mesh.string("mass_matrix", allowed=MASS_MATRICES)
    mesh.finish()
    integ = root.section("time_integration")
    dt = integ.quantity("dt", "s", minimum=0.0, exclusive_minimum=True, maximum=1.0)
    rho_inf = integ.quantity("spectral_radius_infinity", "1", minimum=0.5, maximum=1.0)
    ray_m = integ.quantity("rayleigh_mass", "1/s", minimum=0.0)
    ray_k = integ.quantity("rayleigh_stiffness", "s", minimum=0.0)
    integ.finish()
    root.finish()

    if elements_per_bellows is not None:
        if not 1 <= elements_per_bellows <= 200:
            raise BhaError(f"elements per bellows must be between 1 and 200, got {elements_per_bellows}")
        elements = elements_per_bellows
    if mass is not None:
        if mass not in MASS_MATRICES:
            raise BhaError(f"mass matrix must be one of {', '.join(MASS_MATRICES)}, got {mass!r}")
        mass_kind = mass
    if pressure_pa is not None:
        pressures = np.full(n, _override(pressure_pa, "pressure", "Pa", 0.0))
    if flow_velocity_m_s is not None:
        flows = np.full(n, _override(flow_velocity_m_s, "flow velocity", "m/s", 0.0))
    if dt_s is not None:
        dt = _override(dt_s, "time step", "s", 0.0, exclusive=True)
    return PaperModel(PaperParameters(
        youngs_modulus_pa=youngs, second_moment_m4=inertia, mean_radius_m=radius,
        mass_per_length_kg_m=mass_per_length, bellows_length_m=length, flow_area_m2=flow_area,
        fluid_density_kg_m3=fluid_density, pressures_pa=pressures, flow_velocities_m_s=flows,
        plate_forces_n=plate_forces, elements_per_bellows=elements, mass_matrix=mass_kind,
        dt_s=dt, rho_inf=rho_inf, rayleigh_mass_1_s=ray_m, rayleigh_stiffness_s=ray_k))


def _override(value: float, what: str, unit: str, minimum: float, exclusive: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < minimum or (exclusive and v == minimum):
        raise BhaError(f"{what} must be a finite number {'>' if exclusive else '>='} {minimum:g} {unit}, got {value}")
    return v
