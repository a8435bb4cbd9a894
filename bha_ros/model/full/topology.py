"""Meshes of the `full` model: the two-section arm and a plain clamped rod.

Arm masters: 0 the clamped base plate, then per section the interior masters followed by
its end plate (this order keeps the tangent banded). Every bellows is a chain of
`elements_per_bellows` corotational elements from its start plate (offset d_i) to its end
plate (same offset). Interior masters are either one node per bellows (free bellows, which
can bow apart between the plates) or, with `tied_by_rings`, one rigid ring per node level
carrying the three bellows at their offsets (the section's cross-section stays rigid, as in
a one-piece segment whose chambers are joined along their length).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bha_ros.model.end_effector import tip_load
from bha_ros.model.full.params import FullParams
from bha_ros.model.full.structure import Structure


@dataclass(frozen=True)
class ArmLayout:
    """Where the parts of the arm sit in its Structure.

    Attributes:
        plate_masters: (3,) master index of the base plate and of each section's end plate.
        bellows_elements: (6, n_e) element indices of each bellows, base to tip.
        element_bellows: (n_el,) which bellows each element belongs to.
    """

    plate_masters: np.ndarray
    bellows_elements: np.ndarray
    element_bellows: np.ndarray


def bellows_angles_rad() -> np.ndarray:
    """Angles of bellows 1, 2, 3 of a section around the base z axis (bellows 1 on +x)."""
    return np.arange(3) * (2.0 * np.pi / 3.0)


def arm_structure(params: FullParams) -> tuple[Structure, ArmLayout]:
    """Build the arm's Structure (masses included) from its parameters."""
    n_e = params.elements_per_bellows
    mpl = params.mass_per_length_kg_m
    angles = bellows_angles_rad()
    x0 = [np.zeros(3)]
    mass, first, inertia = [0.0], [np.zeros(3)], [np.zeros((3, 3))]
    ends_m, ends_d, elem_bellows = [], [], []
    plates = [0]
    offsets = []
    z0 = 0.0
    for s in range(2):
        length = params.section_lengths_m[s]
        l_el = length / n_e
        start_plate = plates[-1]
        section_offsets = [params.bellows_offset_m[s] * np.array([np.cos(a), np.sin(a), 0.0]) for a in angles]
        rings = []
        if params.tied_by_rings:
            for k in range(1, n_e):
                rings.append(len(x0))
                x0.append(np.array([0.0, 0.0, z0 + k * l_el]))
                mass.append(0.0)
                first.append(np.zeros(3))
                inertia.append(np.zeros((3, 3)))
        end_plate = len(x0) + (0 if params.tied_by_rings else 3 * (n_e - 1))  # its index to be
        for i, d in enumerate(section_offsets):
            offsets.append(d)
            chain = [(start_plate, d)]
            for k in range(1, n_e):
                if params.tied_by_rings:
                    ring = rings[k - 1]
                    chain.append((ring, d))
                    _add_point_mass(mass, first, inertia, ring, mpl * l_el, d, l_el)
                    continue
                chain.append((len(x0), np.zeros(3)))
                x0.append(d + np.array([0.0, 0.0, z0 + k * l_el]))
                mass.append(mpl * l_el)
                first.append(np.zeros(3))
                inertia.append(np.eye(3) * mpl * l_el**3 / 12.0)
            chain.append((end_plate, d))
            for k in range(n_e):
                ends_m.append((chain[k][0], chain[k + 1][0]))
                ends_d.append((chain[k][1], chain[k + 1][1]))
                elem_bellows.append(3 * s + i)
        z0 += length
        x0.append(np.array([0.0, 0.0, z0]))
        plates.append(len(x0) - 1)
        mp = params.plate_mass_kg[s]
        rp = params.plate_radius_m
        mass.append(mp)
        first.append(np.zeros(3))
        inertia.append(np.diag([mp * rp**2 / 4, mp * rp**2 / 4, mp * rp**2 / 2]))
    # bellows end masses (half an element) sit on the plates at their offsets
    for s in range(2):
        l_el = params.section_lengths_m[s] / n_e
        for i in range(3):
            for plate in (plates[s], plates[s + 1]):
                _add_point_mass(mass, first, inertia, plate, mpl * l_el / 2.0, offsets[3 * s + i], l_el)
    # the end effector at rest (0 Pa on its channels); FullArmModel moves it with the joint
    tip = plates[2]
    body = tip_load(params.end_effector, params.end_effector.rotation_angle_rad(0.0))
    mass[tip] += body.mass_kg
    first[tip] = first[tip] + body.first_moment_kg_m
    inertia[tip] = inertia[tip] + body.inertia_kg_m2
    fixed = np.zeros(len(x0), dtype=bool)
    fixed[0] = True
    first_moment = np.array(first)
    # the three bellows ends of a plate balance exactly; drop the rounding of that sum
    first_moment[np.abs(first_moment) < 1e-12] = 0.0
    section_of = np.array(elem_bellows) // 3
    structure = Structure(
        x0=np.array(x0), fixed=fixed, end_master=np.array(ends_m), end_offset=np.array(ends_d),
        mass=np.array(mass), first_moment=first_moment, inertia=np.array(inertia),
        element_mass=mpl * np.array(params.section_lengths_m)[section_of] / n_e,
        consistent_mass=params.mass_matrix == "consistent", variable_masters=(tip,))
    layout = ArmLayout(
        plate_masters=np.array(plates),
        bellows_elements=np.arange(6 * n_e).reshape(6, n_e),
        element_bellows=np.array(elem_bellows))
    return structure, layout


def _add_point_mass(mass: list, first: list, inertia: list, master: int, m: float,
                    d: np.ndarray, l_el: float) -> None:
    """Add a bellows node's lumped mass m at offset d of a master; its own rotary inertia is
    the Hermite lumping m l^2 / 12 (isotropic), plus the parallel-axis term."""
    mass[master] += m
    first[master] = first[master] + m * d
    inertia[master] = inertia[master] + m * ((d @ d) * np.eye(3) - np.outer(d, d) + np.eye(3) * l_el**2 / 12.0)


def rod_structure(length_m: float, elements: int, mass_per_length_kg_m: float,
                  consistent_mass: bool = False) -> Structure:
    """A straight rod along z, clamped at z = 0, `elements` equal elements; lumped masses
    (Hermite lumping m l / 2 and (m l / 2)(l^2 / 12) per element end) or consistent."""
    l_el = length_m / elements
    n = elements + 1
    x0 = np.zeros((n, 3))
    x0[:, 2] = np.linspace(0.0, length_m, n)
    mass = np.full(n, mass_per_length_kg_m * l_el)
    mass[[0, -1]] /= 2.0
    j = mass_per_length_kg_m * l_el**3 / 12.0
    inertia = np.tile(np.eye(3) * j, (n, 1, 1))
    inertia[[0, -1]] /= 2.0
    fixed = np.zeros(n, dtype=bool)
    fixed[0] = True
    return Structure(
        x0=x0, fixed=fixed, end_master=np.stack([np.arange(elements), np.arange(1, n)], axis=1),
        end_offset=np.zeros((elements, 2, 3)), mass=mass, first_moment=np.zeros((n, 3)),
        inertia=inertia, element_mass=np.full(elements, mass_per_length_kg_m * l_el),
        consistent_mass=consistent_mass)
