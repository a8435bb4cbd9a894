"""Planar frames of Hermite beams joined at shared nodes (the paper model's assembly).

Each beam runs along +z from one joint to another and is split into equal Hermite cubic
elements (elements.py). A joint is one node shared by every beam that starts or ends there,
which is how a rigid plate with zero bellows offset ties the bellows' end nodes together:
they share w and slope. Boundary conditions fix single degrees of freedom at joints
(w: clamp or pin, theta: clamp). The assembled matrices are over the free DOFs only.

DOFs: node k has w (transverse displacement along x, m) at 2k and theta = dw/dz (rad) at
2k + 1. A generalized force on w is a force along +x (N); on theta a moment about +y (N m),
which turns the tangent from +z towards +x.
"""
from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from bha_ros.model import elements

MASS_MATRICES = ("lumped", "consistent")
_DOF_NAMES = {"w": 0, "theta": 1}


@dataclass(frozen=True)
class BeamSpec:
    """One straight beam between two joints.

    Attributes:
        start_joint, end_joint: joint indices; the end joint must lie further along +z.
        elements: number of equal elements (>= 1).
        bending_stiffness_nm2: EI, N m^2 (> 0).
        mass_per_length_kg_m: mass per unit length, kg/m (> 0).
    """

    start_joint: int
    end_joint: int
    elements: int
    bending_stiffness_nm2: float
    mass_per_length_kg_m: float


class PlanarStructure:
    """Beams and joints in the x-z plane, assembled once into matrices over the free DOFs.

    Args:
        joint_z_m: z coordinate of each joint, m.
        beams: the beams; beam b's interior nodes get indices after all joints.
        fixed: (joint, "w" | "theta") pairs held at zero.
        mass_matrix: "lumped" (the seed's diag(1, l^2/12, 1, l^2/12) m l / 2) or "consistent".

    Raises:
        ValueError: a beam refers to a missing joint, has no elements, non-positive
            length, stiffness or mass; or an unknown DOF / mass-matrix name.
    """

    def __init__(self, joint_z_m: Sequence[float], beams: Sequence[BeamSpec],
                 fixed: Iterable[tuple[int, str]], mass_matrix: str = "lumped") -> None:
        if mass_matrix not in MASS_MATRICES:
            raise ValueError(f"mass_matrix must be one of {MASS_MATRICES}, got {mass_matrix!r}")
        self.joint_z_m = np.asarray(joint_z_m, dtype=float)
        self.beams = tuple(beams)
        if not self.beams:
            raise ValueError("a structure needs at least one beam")
        n_joints = len(self.joint_z_m)

        # Node list of every beam, base to tip: joint, interior nodes, joint.
        self.beam_nodes: list[np.ndarray] = []
        node_z = list(self.joint_z_m)
        for b, beam in enumerate(self.beams):
            self._check_beam(b, beam, n_joints)
            z0, z1 = self.joint_z_m[beam.start_joint], self.joint_z_m[beam.end_joint]
            if not z1 > z0:
                raise ValueError(f"beam {b}: end joint must lie above its start joint (z {z0:g} -> {z1:g} m)")
            first = len(node_z)
            interior = list(range(first, first + beam.elements - 1))
            node_z.extend(z0 + (z1 - z0) * np.arange(1, beam.elements) / beam.elements)
            self.beam_nodes.append(np.array([beam.start_joint, *interior, beam.end_joint]))
        self.node_z_m = np.asarray(node_z)
        self.n_full = 2 * len(node_z)

        fixed_dofs = set()
        for joint, name in fixed:
            if name not in _DOF_NAMES or not 0 <= joint < n_joints:
                raise ValueError(f"cannot fix {name!r} at joint {joint}")
            fixed_dofs.add(2 * joint + _DOF_NAMES[name])
        self.free = np.array([d for d in range(self.n_full) if d not in fixed_dofs], dtype=int)
        self._reduced_index = np.full(self.n_full, -1)
        self._reduced_index[self.free] = np.arange(len(self.free))

        self.bending_stiffness = self._assemble(lambda beam, l: elements.bending_stiffness(
            beam.bending_stiffness_nm2, l))
        # Geometric stiffness of each beam for a unit axial force (1 N tension): the full
        # stiffness for axial forces N_b is then bending + sum_b N_b * unit_geometric[b].
        self.unit_geometric = [self._assemble(lambda _beam, l: elements.geometric_stiffness(1.0, l), only=b)
                               for b in range(len(self.beams))]
        # The same on the union of their non-zero entries (flat indices, one row per beam):
        # stiffness() runs whenever the pressures change, so it is one small product.
        stacked = np.stack([g.ravel() for g in self.unit_geometric])
        self._geometric_entries = np.flatnonzero(np.any(stacked != 0.0, axis=0))
        self._geometric_values = stacked[:, self._geometric_entries]
        mass_fn = elements.lumped_mass if mass_matrix == "lumped" else elements.consistent_mass
        self.mass = self._assemble(lambda beam, l: mass_fn(beam.mass_per_length_kg_m, l))

    @staticmethod
    def _check_beam(b: int, beam: BeamSpec, n_joints: int) -> None:
        if not (0 <= beam.start_joint < n_joints and 0 <= beam.end_joint < n_joints):
            raise ValueError(f"beam {b}: joints {beam.start_joint}->{beam.end_joint} do not exist")
        if beam.elements < 1:
            raise ValueError(f"beam {b}: needs at least 1 element, got {beam.elements}")
        if not beam.bending_stiffness_nm2 > 0 or not beam.mass_per_length_kg_m > 0:
            raise ValueError(f"beam {b}: EI and mass per length must be > 0")

    @property
    def ndof(self) -> int:
        """Number of free DOFs."""
        return len(self.free)

    def element_length_m(self, beam: int) -> float:
        spec = self.beams[beam]
        return float((self.joint_z_m[spec.end_joint] - self.joint_z_m[spec.start_joint]) / spec.elements)

    def _assemble(self, element_matrix, only: int | None = None) -> np.ndarray:
        full = np.zeros((self.n_full, self.n_full))
        for b, beam in enumerate(self.beams):
            if only is not None and b != only:
                continue
            l = self.element_length_m(b)
            nodes = self.beam_nodes[b]
            # DOFs of element e: w, theta of node e then of node e + 1.
            dofs = np.stack([2 * nodes[:-1], 2 * nodes[:-1] + 1, 2 * nodes[1:], 2 * nodes[1:] + 1], axis=1)
            ke = element_matrix(beam, l)
            np.add.at(full, (dofs[:, :, None], dofs[:, None, :]), ke)
        return full[np.ix_(self.free, self.free)]

    def stiffness(self, axial_forces_n: Sequence[float] | np.ndarray) -> np.ndarray:
        """Bending plus geometric stiffness for one axial force per beam (N, > 0 tension)."""
        forces = np.asarray(axial_forces_n, dtype=float)
        if forces.shape != (len(self.beams),):
            raise ValueError(f"need one axial force per beam ({len(self.beams)}), got shape {forces.shape}")
        k = self.bending_stiffness.copy()
        k.reshape(-1)[self._geometric_entries] += forces @ self._geometric_values
        return k

    def dof(self, joint_or_node: int, name: str) -> int:
        """Index in the free-DOF vector of a node's w or theta.

        Raises:
            ValueError: that DOF is fixed.
        """
        i = self._reduced_index[2 * joint_or_node + _DOF_NAMES[name]]
        if i < 0:
            raise ValueError(f"{name} at node {joint_or_node} is fixed")
        return int(i)

    def load_vector(self, joint_loads: Mapping[int, tuple[float, float]]) -> np.ndarray:
        """Free-DOF load vector from {joint: (force along x in N, moment about y in N m)}."""
        f = np.zeros(self.ndof)
        for joint, (force, moment) in joint_loads.items():
            if force:
                f[self.dof(joint, "w")] += force
            if moment:
                f[self.dof(joint, "theta")] += moment
        return f
