"""The `full` model's parameters: one typed structure, SI units, so that an identification
step can fit them and a controller test can build a deliberately wrong model with `scaled`.

Geometry: two bending sections in series, each of three bellows at radius
`bellows_offset_m[s]` from the section axis, bellows i (i = 0, 1, 2) at angle i * 120 deg
around the base z axis, bellows 0 on +x. A rigid plate closes each section; the end
effector (rotation section and gripper, bha_ros.model.end_effector) sits on the last plate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from bha_ros.errors import BhaError
from bha_ros.model.end_effector import EndEffectorParams

MASS_MATRICES = ("lumped", "consistent")
# "hht": one HHT-alpha step per dt_s; "adaptive": HHT substeps under error control within
# each dt_s (bha_ros/model/full/adaptive.py)
INTEGRATORS = ("hht", "adaptive")

# Names accepted by FullParams.scaled and the fields they multiply.
SCALABLE = {
    "axial_stiffness": ("axial_stiffness_n_m",),
    "effective_area": ("effective_area_m2",),
    "bending_stiffness": ("bending_stiffness_nm2",),
    "torsional_stiffness": ("torsional_stiffness_nm2",),
    "mass": ("mass_per_length_kg_m", "plate_mass_kg", "end_effector"),
    "damping": ("damping_mass_1_s", "damping_stiffness_s"),
}


@dataclass(frozen=True)
class FullParams:
    """All parameters of the `full` arm model (see config/arm.yaml for values and sources)."""

    # bellows (the same in both sections)
    section_lengths_m: tuple[float, float]     # unpressurised bellows length of each section
    bellows_offset_m: tuple[float, float]      # radius of the bellows axes in each section
    tied_by_rings: bool                        # rigid rings join the bellows at every node level
    bending_stiffness_nm2: float               # EI of one bellows
    torsional_stiffness_nm2: float             # GJ of one bellows
    mass_per_length_kg_m: float                # of one bellows
    axial_stiffness_n_m: float                 # k_axial of one unpressurised bellows, N/m
    effective_area_m2: float                   # pressure force = p * A_eff
    axial_stiffening_strain: float | None      # None: linear elongation law (see kernel.material_at)
    stiffening_area_m2: float                  # paper's stiffening tension p * this area
    flow_area_m2: float                        # area of the air flow, for rho A V^2
    air_density_kg_m3: float
    flow_velocity_m_s: tuple[float, ...]       # (6,) through-flow per bellows
    # rigid bodies
    plate_mass_kg: tuple[float, float]         # end plate of each section
    plate_radius_m: float                      # plates as thin discs, for their inertia
    end_effector: EndEffectorParams            # rotation section + gripper, on plate 2
    # loads, base, damping
    base_rotation_vector_rad: tuple[float, float, float]  # base frame in the world frame
    gravity_m_s2: float                        # world gravity is (0, 0, -g)
    damping_mass_1_s: float                    # Rayleigh C = a M + b K: a
    damping_stiffness_s: float                 # b
    # numerics
    mass_matrix: str                           # "lumped" (the seed paper's) or "consistent"
    elements_per_bellows: int
    dt_s: float
    hht_alpha: float                           # HHT-alpha in [-1/3, 0]; 0 = trapezoidal rule
    max_pressure_pa: float
    integrator: str = "hht"                    # one of INTEGRATORS
    error_tolerance_m: float = 1e-5            # adaptive: local error per substep, m

    def __post_init__(self) -> None:
        if len(self.flow_velocity_m_s) != 6:
            raise BhaError(f"flow velocity needs 6 values (one per bellows), got {len(self.flow_velocity_m_s)}")
        if not -1.0 / 3.0 <= self.hht_alpha <= 0.0:
            raise BhaError(f"hht_alpha {self.hht_alpha:g} not allowed: must be in [-1/3, 0]")
        if self.mass_matrix not in MASS_MATRICES:
            raise BhaError(f"mass matrix {self.mass_matrix!r} not allowed; allowed: {', '.join(MASS_MATRICES)}")
        if self.elements_per_bellows < 1:
            raise BhaError(f"elements per bellows {self.elements_per_bellows} not allowed: must be >= 1")
        if self.integrator not in INTEGRATORS:
            raise BhaError(f"integrator {self.integrator!r} not allowed; allowed: {', '.join(INTEGRATORS)}")
        if not self.error_tolerance_m > 0:
            raise BhaError(f"error tolerance {self.error_tolerance_m:g} m not allowed: must be > 0")
        if not self.dt_s > 0:
            raise BhaError(f"time step {self.dt_s:g} s not allowed: must be > 0")

    def scaled(self, **factors: float) -> FullParams:
        """A copy with some parameters multiplied, e.g. ``scaled(axial_stiffness=1.2)``.

        Allowed names: the keys of SCALABLE. Raises BhaError for an unknown name or a
        factor that is not a positive finite number.
        """
        changes: dict = {}
        for name, factor in factors.items():
            if name not in SCALABLE:
                raise BhaError(f"cannot scale {name!r}; allowed: {', '.join(SCALABLE)}")
            if not (isinstance(factor, (int, float)) and math.isfinite(factor) and factor > 0):
                raise BhaError(f"scale factor for {name!r} must be a positive number, got {factor!r}")
            for attr in SCALABLE[name]:
                changes[attr] = scale_value(changes.get(attr, getattr(self, attr)), factor)
        return replace(self, **changes)


def scale_value(value, factor: float):
    """A FullParams field's value multiplied by factor: each entry of a tuple, the masses of
    the end effector, else the number."""
    if isinstance(value, EndEffectorParams):
        return value.scaled_mass(factor)
    return tuple(v * factor for v in value) if isinstance(value, tuple) else value * factor
