"""The parameters `bha identify --fit` can fit: where each lives and which data show it.

Every parameter is fitted as a positive factor on its starting value (the config's), so
vectors (one offset per section, one mass per plate) keep their ratios and the fit works
on the logarithm of that factor (scale-free, positive by construction).

Stages: `static` parameters change the equilibria (fitted to the settled holds of the
staircase), `dynamic` ones only the time response (fitted to the steps and multisines with
the static ones fixed), `valve` ones the valve terminal's pressure response (fitted to the
measured against the commanded pressures; they are simulator parameters, not arm.yaml's).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

from bha_ros.errors import BhaError
from bha_ros.model.end_effector import EndEffectorParams
from bha_ros.model.full.params import FullParams, scale_value

STAGES = ("static", "dynamic", "valve")


@dataclass(frozen=True)
class Fittable:
    """One fittable parameter.

    Attributes:
        name: what the user types after --fit.
        stage: "static", "dynamic" or "valve".
        config_keys: dotted keys in the model config the factor multiplies (valve: the
            simulator parameter's name).
        unit: the unit of the config value(s).
        fields: FullParams fields the factor multiplies (valve: none).
        description: one line for --help and the report.
    """

    name: str
    stage: str
    config_keys: tuple[str, ...]
    unit: str
    fields: tuple[str, ...]
    description: str


FITTABLE: dict[str, Fittable] = {f.name: f for f in (
    Fittable("bellows_offset", "static", ("bellows.offset",), "m", ("bellows_offset_m",),
             "radius of the bellows axes in each section (one factor for both sections)"),
    Fittable("axial_stiffness", "static", ("bellows.axial_stiffness",), "N/m", ("axial_stiffness_n_m",),
             "axial stiffness of one unpressurised bellows"),
    Fittable("effective_area", "static", ("bellows.effective_area",), "m^2", ("effective_area_m2",),
             "effective area of one bellows (pressure force = p A_eff)"),
    Fittable("youngs_modulus", "static", ("bellows.youngs_modulus",), "Pa",
             ("bending_stiffness_nm2", "torsional_stiffness_nm2"),
             "equivalent pipe's Young's modulus (bending and torsional stiffness of a bellows)"),
    Fittable("mass_per_length", "static", ("bellows.mass_per_length",), "kg/m", ("mass_per_length_kg_m",),
             "mass of one bellows per length"),
    Fittable("plate_mass", "static", ("plates.mass",), "kg", ("plate_mass_kg",),
             "mass of each section's end plate (one factor for both)"),
    Fittable("end_effector_mass", "static", ("end_effector.rotation.mass", "end_effector.gripper.mass"), "kg",
             ("end_effector",), "masses of the rotation section and the gripper (one factor for both)"),
    Fittable("damping_mass", "dynamic", ("damping.mass_coefficient",), "1/s", ("damping_mass_1_s",),
             "Rayleigh damping: mass-proportional coefficient"),
    Fittable("damping_stiffness", "dynamic", ("damping.stiffness_coefficient",), "s", ("damping_stiffness_s",),
             "Rayleigh damping: stiffness-proportional coefficient"),
    Fittable("damping", "dynamic", ("damping.mass_coefficient", "damping.stiffness_coefficient"), "1/s, s",
             ("damping_mass_1_s", "damping_stiffness_s"),
             "both Rayleigh damping coefficients by one factor (their ratio kept)"),
    Fittable("valve_time_constant", "valve", ("valve_time_constant",), "s", (),
             "valve terminal's pressure lag (simulator parameter)"),
    Fittable("valve_rate_limit", "valve", ("valve_rate_limit",), "Pa/s", (),
             "valve terminal's largest pressure slope (simulator parameter)"),
)}


def check_names(names: Sequence[str]) -> list[Fittable]:
    """The Fittables for these --fit names, in the order given.

    Raises:
        BhaError: an unknown or repeated name, or `damping` with one of its coefficients.
    """
    if not names:
        raise BhaError(f"--fit needs at least one parameter; allowed: {', '.join(FITTABLE)}")
    out: list[Fittable] = []
    for name in names:
        if name not in FITTABLE:
            raise BhaError(f"--fit {name}: unknown parameter; allowed: {', '.join(FITTABLE)}")
        if any(f.name == name for f in out):
            raise BhaError(f"--fit {name}: given twice")
        out.append(FITTABLE[name])
    fields = [field for f in out for field in f.fields]
    if len(fields) != len(set(fields)):
        raise BhaError("--fit damping scales both damping coefficients: give it or damping_mass/"
                       "damping_stiffness, not both")
    return out


def field_value(params: FullParams, field: str):
    """A fitted FullParams field as numbers: the value, or the end effector's two body
    masses (kg, rotation section then gripper)."""
    value = getattr(params, field)
    if isinstance(value, EndEffectorParams):
        return (value.rotation_body.mass_kg, value.gripper_body.mass_kg)
    return value


def with_factors(params: FullParams, factors: Mapping[str, float]) -> FullParams:
    """`params` with the fields of each named (non-valve) parameter multiplied by its factor."""
    changes: dict = {}
    for name, factor in factors.items():
        for field in FITTABLE[name].fields:
            changes[field] = scale_value(getattr(params, field), factor)
    return replace(params, **changes)
