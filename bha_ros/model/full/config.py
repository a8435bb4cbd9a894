"""Reading the `full` model's parameters from a config file (config/arm.yaml)."""
from __future__ import annotations

import math

from bha_ros.config_file import Section
from bha_ros.model.end_effector import end_effector_from_config
from bha_ros.model.full.params import INTEGRATORS, MASS_MATRICES, FullParams


def params_from_config(root: Section) -> FullParams:
    """Read every section of a `model: full` config into FullParams.

    Raises:
        ConfigError: a key is missing, unknown, of the wrong unit or out of range.
    """
    b = root.section("bellows")
    lengths = b.quantity("length", "m", minimum=0.0, exclusive_minimum=True, length=2)
    offsets = b.quantity("offset", "m", minimum=0.0, length=2)
    rings = b.boolean("tied_by_rings")
    e_mod = b.quantity("youngs_modulus", "Pa", minimum=0.0, exclusive_minimum=True)
    radius = b.quantity("mean_radius", "m", minimum=0.0, exclusive_minimum=True)
    wall = b.quantity("wall_thickness", "m", minimum=0.0, exclusive_minimum=True)
    nu = b.quantity("poisson_ratio", "1", minimum=0.0, maximum=0.5)
    mpl = b.quantity("mass_per_length", "kg/m", minimum=0.0, exclusive_minimum=True)
    k_axial = b.quantity("axial_stiffness", "N/m", minimum=0.0, exclusive_minimum=True)
    a_eff = b.quantity("effective_area", "m^2", minimum=0.0)
    stiffening_strain = b.quantity("axial_stiffening_strain", "1", minimum=0.0,
                                   exclusive_minimum=True, default=None)
    a_stiff = b.quantity("stiffening_area", "m^2", minimum=0.0)
    flow_area = b.quantity("flow_area", "m^2", minimum=0.0)
    rho_air = b.quantity("air_density", "kg/m^3", minimum=0.0)
    flow = b.quantity("flow_velocity", "m/s", length=6)
    b.finish()
    if wall >= 2 * radius:
        raise b.error("wall_thickness", f"{wall:g} m not allowed: must be < twice mean_radius ({2 * radius:g} m)")
    # Thin-walled tube, as the seed paper's pipe: I = pi R^3 t, J = 2 I.
    inertia = math.pi * radius**3 * wall

    plates = root.section("plates")
    plate_mass = plates.quantity("mass", "kg", minimum=0.0, length=2)
    plate_radius = plates.quantity("radius", "m", minimum=0.0)
    plates.finish()

    base = root.section("base")
    base_rot = base.quantity("rotation_vector", "rad", length=3)
    base.finish()
    gravity = root.quantity("gravity", "m/s^2", minimum=0.0)

    damping = root.section("damping")
    d_mass = damping.quantity("mass_coefficient", "1/s", minimum=0.0)
    d_stiff = damping.quantity("stiffness_coefficient", "s", minimum=0.0)
    damping.finish()

    num = root.section("numerics")
    n_e = num.integer("elements_per_bellows", minimum=1, maximum=20)
    mass_matrix = num.string("mass_matrix", allowed=MASS_MATRICES)
    dt = num.quantity("time_step", "s", minimum=0.0, exclusive_minimum=True, maximum=0.1)
    alpha = num.quantity("hht_alpha", "1", minimum=-1.0 / 3.0, maximum=0.0)
    integrator = num.string("integrator", allowed=INTEGRATORS, default="hht")
    tolerance = num.quantity("error_tolerance", "m", minimum=0.0, exclusive_minimum=True, maximum=0.01,
                             default=FullParams.error_tolerance_m)
    num.finish()
    p_max = root.quantity("pressure_max", "Pa", minimum=0.0, exclusive_minimum=True)
    end_effector = end_effector_from_config(root, p_max)
    root.finish()

    return FullParams(
        section_lengths_m=(float(lengths[0]), float(lengths[1])),
        bellows_offset_m=(float(offsets[0]), float(offsets[1])),
        tied_by_rings=rings,
        bending_stiffness_nm2=e_mod * inertia,
        torsional_stiffness_nm2=e_mod / (2.0 * (1.0 + nu)) * 2.0 * inertia,
        mass_per_length_kg_m=mpl,
        axial_stiffness_n_m=k_axial,
        effective_area_m2=a_eff,
        axial_stiffening_strain=stiffening_strain,
        stiffening_area_m2=a_stiff,
        flow_area_m2=flow_area,
        air_density_kg_m3=rho_air,
        flow_velocity_m_s=tuple(float(v) for v in flow),
        plate_mass_kg=(float(plate_mass[0]), float(plate_mass[1])),
        plate_radius_m=plate_radius,
        end_effector=end_effector,
        base_rotation_vector_rad=(float(base_rot[0]), float(base_rot[1]), float(base_rot[2])),
        gravity_m_s2=gravity,
        damping_mass_1_s=d_mass,
        damping_stiffness_s=d_stiff,
        mass_matrix=mass_matrix,
        elements_per_bellows=n_e,
        dt_s=dt,
        hht_alpha=alpha,
        max_pressure_pa=p_max,
        integrator=integrator,
        error_tolerance_m=float(tolerance),
    )
