"""A structure of rigid masters (nodes and plates, 6 DOF each) joined by corotational beam
elements, with the vectorised assembly of energy, forces and tangent stiffness.

Every element end is attached to a master at an offset fixed in the master's frame
(zero for a beam node, the bellows position for a plate): the master-slave constraint of a
rigid plate is exact and adds no DOF. Masters listed as fixed (the clamped base) carry no
DOF. DOF of a free master: translation (m), then spatial rotation increment (rad).

The compiled path (kernel.py) takes the element tangent in closed form (element_kernel.py).
The numpy path, the fallback without numba, takes the forward difference of the analytic
element forces in master coordinates (12 per element, all elements and perturbations in
one vectorised call), so it includes the same geometric terms of the corotational frame
and of the plate offsets; its error (about 1e-6 of the largest entry) only slows Newton's
quadratic convergence imperceptibly.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from bha_ros.model import banded
from bha_ros.model.full import kernel
from bha_ros.model.full.corotational import ElementMaterial, cross, element_arc_length, element_energy_forces
from bha_ros.model.full.rotations import exp_so3, skew

_H_X = 1e-8     # m, finite-difference step for translations
_H_R = 1e-7     # rad, for rotations


class KernelMesh(NamedTuple):
    """The topology in the form the compiled kernel takes."""

    end_master: np.ndarray  # (n_el, 2) master of each element end
    offsets: np.ndarray     # (n_el, 2, 3) end offsets in the master frames, m
    dofs: np.ndarray        # (n_el, 12) DOF index of each element DOF, -1 if clamped
    free: np.ndarray        # (n_free,) free masters
    ndof: int
    half_band: int          # largest |i - j| of a non-zero entry of the step's matrices


class KernelInertia(NamedTuple):
    """The mass distribution in the form the compiled kernel takes (see Structure)."""

    base_mass: np.ndarray       # rotation-independent part of the mass matrix, banded
    mass: np.ndarray            # (n_masters,) kg
    rotating: np.ndarray        # free masters whose mass blocks depend on their rotation
    dof_of_master: np.ndarray   # (n_masters,) free index, -1 if clamped
    first_moment: np.ndarray    # (n_masters, 3) kg m
    inertia: np.ndarray         # (n_masters, 3, 3) kg m^2
    element_mass: np.ndarray    # (n_el,) kg if the mass is consistent, else empty
    offset_masses: np.ndarray   # free index of masters with a mass off the master point
    offset_moments: np.ndarray  # (len(offset_masses), 3) their first moments, kg m


@dataclass
class Structure:
    """Topology, reference configuration and mass of a beam-and-plate structure.

    Attributes:
        x0: (n_masters, 3) reference positions of the masters, m.
        fixed: (n_masters,) True for clamped masters.
        end_master: (n_el, 2) master index of each element end.
        end_offset: (n_el, 2, 3) offset of each end in its master's frame, m.
        mass: (n_masters,) mass lumped on each master, kg.
        first_moment: (n_masters, 3) sum of m * offset of that mass, master frame, kg m.
        inertia: (n_masters, 3, 3) inertia about the master point, master frame, kg m^2.
        element_mass: (n_el,) mass of each element, kg; its halves are included in the
            lumped master masses above (which gravity always uses).
        consistent_mass: False: the inertia is the lumped one (the seed paper's);
            True: each element's lumped share is replaced by its consistent mass (Hermite
            cubic transversely, linear axially, in the element's current chord frame), so
            that frequencies converge as h^4 instead of h^2.
        variable_masters: free masters whose mass, first moment and inertia may change
            after construction (`set_master_body`; the full model's last plate, whose end
            effector turns).
    """

    x0: np.ndarray
    fixed: np.ndarray
    end_master: np.ndarray
    end_offset: np.ndarray
    mass: np.ndarray
    first_moment: np.ndarray
    inertia: np.ndarray
    element_mass: np.ndarray | None = None
    consistent_mass: bool = False
    variable_masters: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        self.mass = np.array(self.mass, dtype=float)  # own arrays: set_master_body writes into them
        self.first_moment = np.array(self.first_moment, dtype=float)
        self.inertia = np.array(self.inertia, dtype=float)
        free = np.flatnonzero(~self.fixed)
        self.free = free
        self.dof_of_master = np.full(len(self.x0), -1)
        self.dof_of_master[free] = np.arange(len(free))
        self.ndof = 6 * len(free)
        dump = self.ndof  # index collecting the entries of clamped DOF
        base = self.dof_of_master[self.end_master]  # (n_el, 2)
        idx = np.where(base[..., None] >= 0, 6 * base[..., None] + np.arange(6), dump)
        self.element_dofs = idx.reshape(len(self.end_master), 12)
        n = self.ndof + 1
        self._k_index = (self.element_dofs[:, :, None] * n + self.element_dofs[:, None, :]).ravel()
        self._off1 = self.end_offset[:, 0].T.copy()  # (3, n_el)
        self._off2 = self.end_offset[:, 1].T.copy()
        self._shift, self._rot = _perturbations()
        self._steps = np.where(np.arange(12) % 6 < 3, _H_X, _H_R)
        # masters whose mass blocks depend on their rotation (offset or anisotropic mass)
        iso = np.array([np.allclose(j, j[0, 0] * np.eye(3)) for j in self.inertia])
        variable = np.zeros(len(self.x0), dtype=bool)
        variable[list(self.variable_masters)] = True
        if np.any(variable & self.fixed):
            raise ValueError("a variable master must be free")
        self._rotating = np.flatnonzero(np.any(self.first_moment != 0, axis=1) | ~iso | variable)
        self._rotating = np.intersect1d(self._rotating, free)
        self._offset_masses = np.flatnonzero(np.any(self.first_moment[free] != 0, axis=1) | variable[free])
        base_mass = np.zeros((self.ndof, self.ndof))
        for j, m in enumerate(free):
            base_mass[6 * j:6 * j + 3, 6 * j:6 * j + 3] = self.mass[m] * np.eye(3)
            base_mass[6 * j + 3:6 * j + 6, 6 * j + 3:6 * j + 6] = self.inertia[m]
        self._base_mass = base_mass
        self._gravity_cache: tuple = (None, None)
        self.compiled = kernel.AVAILABLE  # False: use the numpy implementation
        kernel_dofs = np.where(self.element_dofs == self.ndof, -1, self.element_dofs)
        spread = [row[row >= 0].max() - row[row >= 0].min() for row in kernel_dofs if np.any(row >= 0)]
        self.half_band = int(max([5, *spread]))  # a master's own 6 x 6 block at least
        self.kernel_mesh = KernelMesh(
            end_master=self.end_master, offsets=np.asarray(self.end_offset, dtype=float),
            dofs=kernel_dofs, free=free, ndof=self.ndof, half_band=self.half_band)
        self.kernel_inertia = KernelInertia(
            base_mass=self.to_band(base_mass), mass=np.asarray(self.mass, dtype=float), rotating=self._rotating,
            dof_of_master=self.dof_of_master, first_moment=np.asarray(self.first_moment, dtype=float),
            inertia=np.asarray(self.inertia, dtype=float),
            element_mass=(np.asarray(self.element_mass, dtype=float) if self.consistent_mass
                          else np.zeros(0)),
            offset_masses=self._offset_masses,
            offset_moments=np.ascontiguousarray(self.first_moment[free[self._offset_masses]],
                                                dtype=float).reshape(-1, 3))

    def set_master_body(self, master: int, mass_kg: float, first_moment_kg_m: np.ndarray,
                        inertia_kg_m2: np.ndarray) -> None:
        """Replace a variable master's mass (kg), first moment ((3,), kg m) and inertia about
        the master point ((3, 3), kg m^2), master frame, in place: every later solve and step
        (compiled or not) uses them.

        Raises:
            ValueError: the master is not one of variable_masters.
        """
        if master not in self.variable_masters:
            raise ValueError(f"master {master} is not variable; variable: {self.variable_masters}")
        j = int(self.dof_of_master[master])
        self.mass[master] = mass_kg
        self.first_moment[master] = first_moment_kg_m
        self.inertia[master] = inertia_kg_m2
        ki = self.kernel_inertia
        for array, name in ((ki.mass, "mass"), (ki.first_moment, "first_moment"), (ki.inertia, "inertia")):
            if array is not getattr(self, name):  # the kernel's copy, should asarray have made one
                array[master] = getattr(self, name)[master]
        self._base_mass[6 * j:6 * j + 3, 6 * j:6 * j + 3] = mass_kg * np.eye(3)
        self._base_mass[6 * j + 3:6 * j + 6, 6 * j + 3:6 * j + 6] = inertia_kg_m2
        ki.base_mass[:] = self.to_band(self._base_mass)
        ki.offset_moments[int(np.flatnonzero(self._offset_masses == j)[0])] = first_moment_kg_m
        self._gravity_cache = (None, None)

    # ---- banded storage ------------------------------------------------------------
    def to_band(self, dense: np.ndarray) -> np.ndarray:
        """(ndof, ndof) matrix -> the kernel's banded storage (entries outside the band,
        zero for every matrix of this structure, dropped)."""
        return banded.to_band(dense, self.half_band)

    def from_band(self, band: np.ndarray) -> np.ndarray:
        """The kernel's banded storage -> (ndof, ndof) matrix."""
        return banded.from_band(band, self.half_band)

    def state_extremes(self, x: np.ndarray, q: np.ndarray, v: np.ndarray,
                       l0: np.ndarray) -> tuple[bool, float, float, float, float]:
        """(finite, smallest and largest element strain, largest element bend in rad,
        largest node speed in m/s) of a state (see kernel.state_extremes; v may be empty)."""
        if self.compiled:
            return kernel.state_extremes(x, q, v, self.end_master, self.kernel_mesh.offsets, l0)
        if not (np.isfinite(x).all() and np.isfinite(q).all() and np.isfinite(v).all()):
            return False, 0.0, 0.0, 0.0, 0.0
        _, arc = self.end_points(x, q)
        strain = arc / l0 - 1.0
        t = q[:, :, 2]
        cos_turn = np.einsum("ni,ni->n", t[self.end_master[:, 0]], t[self.end_master[:, 1]])
        turn = float(np.arccos(np.clip(cos_turn, -1.0, 1.0)).max())
        speed = float(np.sqrt((v.reshape(-1, 6)[:, :3] ** 2).sum(axis=1)).max(initial=0.0))
        return True, float(strain.min()), float(strain.max()), turn, speed

    # ---- configuration -------------------------------------------------------------
    def reference(self) -> tuple[np.ndarray, np.ndarray]:
        """(X, Q): reference master positions and (identity) rotations."""
        return self.x0.copy(), np.tile(np.eye(3), (len(self.x0), 1, 1))

    def update(self, x: np.ndarray, q: np.ndarray, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Apply a DOF increment: X += dx, Q = exp(dtheta) Q on the free masters."""
        if self.compiled:
            return kernel.update(x, q, self.free, delta)
        d = delta.reshape(-1, 6)
        x = x.copy()
        q = q.copy()
        x[self.free] += d[:, :3]
        q[self.free] = exp_so3(d[:, 3:]) @ q[self.free]
        return x, q

    def element_ends(self, x: np.ndarray, q: np.ndarray):
        """Component-first positions (3, n_el) and frames (3, 3, n_el) of both element ends."""
        m1, m2 = self.end_master[:, 0], self.end_master[:, 1]
        q1 = np.transpose(q[m1], (1, 2, 0))
        q2 = np.transpose(q[m2], (1, 2, 0))
        x1 = x[m1].T + np.einsum("ijn,jn->in", q1, self._off1)
        x2 = x[m2].T + np.einsum("ijn,jn->in", q2, self._off2)
        return x1, q1, x2, q2

    def end_points(self, x: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """End positions (n_el, 2, 3), m, and Hermite arc lengths (n_el,), m, of all elements."""
        if self.compiled:
            return kernel.geometry(x, q, self.kernel_mesh)
        x1, r1, x2, r2 = self.element_ends(x, q)
        return np.stack([x1.T, x2.T], axis=1), element_arc_length(x1, r1, x2, r2)

    # ---- elastic part --------------------------------------------------------------
    def internal(self, x: np.ndarray, q: np.ndarray, mat: ElementMaterial,
                 tangent: bool = True) -> tuple[float, np.ndarray, np.ndarray | None]:
        """Strain energy (J), internal force vector (ndof,) and, if asked, the tangent
        stiffness (ndof, ndof)."""
        if self.compiled:
            energy, f, k = kernel.assemble(x, q, self.kernel_mesh, mat, tangent)
            return energy, f, k if tangent else None
        m1, m2 = self.end_master[:, 0], self.end_master[:, 1]
        xm1, xm2 = x[m1].T, x[m2].T                                   # (3, n)
        qm1 = np.transpose(q[m1], (1, 2, 0))                          # (3, 3, n)
        qm2 = np.transpose(q[m2], (1, 2, 0))
        if not tangent:
            energy, f = _master_forces(xm1, qm1, xm2, qm2, self._off1, self._off2, mat)
            return float(energy.sum()), self._assemble_vector(f), None
        # batch b = 0 unperturbed, b = 1..12 one DOF of the element perturbed by +h
        x1 = xm1[:, None] + self._shift[:, :, 0, None]                 # (3, 13, n)
        x2 = xm2[:, None] + self._shift[:, :, 1, None]
        q1 = np.einsum("bij,jkn->ikbn", self._rot[:, 0], qm1)         # (3, 3, 13, n)
        q2 = np.einsum("bij,jkn->ikbn", self._rot[:, 1], qm2)
        energy, f = _master_forces(x1, q1, x2, q2, self._off1[:, None], self._off2[:, None], mat)
        k_el = (f[:, 1:] - f[:, :1]) / self._steps[:, None]          # (12 rows, 12 cols, n)
        return float(energy[0].sum()), self._assemble_vector(f[:, 0]), self._assemble_matrix(k_el)

    def _assemble_vector(self, f_el: np.ndarray) -> np.ndarray:
        """f_el (12, n_el) -> (ndof,)."""
        out = np.bincount(self.element_dofs.ravel(), weights=f_el.T.ravel(), minlength=self.ndof + 1)
        return out[: self.ndof]

    def _assemble_matrix(self, k_el: np.ndarray) -> np.ndarray:
        """k_el (12 rows, 12 cols, n_el) -> (ndof, ndof)."""
        n = self.ndof + 1
        weights = np.transpose(k_el, (2, 0, 1)).ravel()
        out = np.bincount(self._k_index, weights=weights, minlength=n * n).reshape(n, n)
        return out[: self.ndof, : self.ndof]

    # ---- mass and gravity ----------------------------------------------------------
    def mass_matrix(self, x: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Mass matrix (ndof, ndof) in spatial coordinates at the configuration (x, q)."""
        out = self._base_mass.copy()
        if self.compiled:
            kernel.mass_blocks(out, q, self.kernel_inertia, -1)
        else:
            for m in self._rotating:
                i = 6 * self.dof_of_master[m]
                a = skew(q[m] @ self.first_moment[m])
                out[i:i + 3, i + 3:i + 6] = -a
                out[i + 3:i + 6, i:i + 3] = a
                out[i + 3:i + 6, i + 3:i + 6] = q[m] @ self.inertia[m] @ q[m].T
        if self.consistent_mass:
            if self.compiled:
                kernel.consistent_correction(out, x, q, self.kernel_mesh, self.kernel_inertia.element_mass, -1)
            else:
                out += self._assemble_matrix(np.transpose(self._consistent_correction(x, q), (1, 2, 0)))
        return out

    def _consistent_correction(self, x: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Per element, consistent minus lumped mass in master coordinates, (n_el, 12, 12).

        In the chord frame (e along the chord; the section is isotropic, so the transverse
        blocks need no second axis): translations u, rotations th at both ends,
        slope = th x e. Lumped: m/2 and (m/2)(l^2/12) at each end. Consistent: axial
        m/6 [2 1; 1 2], transverse m/420 [156 22l 54 -13l; ... ] (elements.py), and the
        lumped rotary inertia about the chord kept (the Hermite element has none)."""
        ends, _ = self.end_points(x, q)
        c = ends[:, 1] - ends[:, 0]
        l = np.linalg.norm(c, axis=1)
        e = c / l[:, None]
        m = self.element_mass
        if m is None:
            raise ValueError("consistent mass needs element_mass")
        ee = e[:, :, None] * e[:, None, :]
        perp = np.eye(3) - ee
        ex = skew(e)
        k = (m / 420.0)[:, None, None]
        ll = l[:, None, None]
        blocks = np.zeros((len(m), 12, 12))
        uu_diag = (m / 3.0)[:, None, None] * ee + 156.0 * k * perp
        uu_off = (m / 6.0)[:, None, None] * ee + 54.0 * k * perp
        # u_i . (th_j x e) = -u_i^T [e]x th_j, Hermite coefficients w_i theta_j
        coupling = {(0, 0): 22.0, (0, 1): -13.0, (1, 0): 13.0, (1, 1): -22.0}
        theta = {(0, 0): 4.0, (0, 1): -3.0, (1, 0): -3.0, (1, 1): 4.0}
        for i in range(2):
            ui = slice(6 * i, 6 * i + 3)
            ti = slice(6 * i + 3, 6 * i + 6)
            blocks[:, ui, ui] = uu_diag - (m / 2.0)[:, None, None] * np.eye(3)
            for j in range(2):
                uj = slice(6 * j, 6 * j + 3)
                tj = slice(6 * j + 3, 6 * j + 6)
                if i != j:
                    blocks[:, ui, uj] = uu_off
                blocks[:, ui, tj] = -coupling[(i, j)] * k * ll * ex
                blocks[:, tj, ui] = np.transpose(blocks[:, ui, tj], (0, 2, 1))
                blocks[:, ti, tj] = theta[(i, j)] * k * ll**2 * perp
            lumped_rot = (m / 2.0 * l**2 / 12.0)[:, None, None]
            blocks[:, ti, ti] -= lumped_rot * perp  # about the chord the lumped value stays
        # ends at plate offsets: u_end = u_master - [a]x th_master
        t = np.tile(np.eye(12), (len(m), 1, 1))
        for i, master in enumerate((self.end_master[:, 0], self.end_master[:, 1])):
            a = np.einsum("nij,nj->ni", q[master], self.end_offset[:, i])
            t[:, 6 * i:6 * i + 3, 6 * i + 3:6 * i + 6] = -skew(a)
        return np.transpose(t, (0, 2, 1)) @ blocks @ t

    def _lumped_gravity(self, g_vec: np.ndarray) -> np.ndarray:
        """(n_free, 6) weight of the master masses (forces only), cached per field."""
        key = np.asarray(g_vec, dtype=float).tobytes()  # cheaper to compare than a tuple
        if self._gravity_cache[0] != key:
            force = np.zeros((len(self.free), 6))
            force[:, :3] = self.mass[self.free, None] * g_vec
            self._gravity_cache = (key, force)
        return self._gravity_cache[1]

    def gravity(self, x: np.ndarray, q: np.ndarray, g_vec: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """Potential energy (J), generalized force (ndof,) and its contribution to the
        residual's tangent (ndof, ndof) of a uniform field g_vec (m/s^2, base frame) on the
        master masses (a mass off the master point also feels a moment)."""
        free = self.free
        force = self._lumped_gravity(g_vec)
        energy = -float(self.mass[free] @ (x[free] @ g_vec))
        stiff = np.zeros((self.ndof, self.ndof))
        if len(self._offset_masses) == 0:
            return energy, force.ravel(), stiff
        force = force.copy()
        for j in self._offset_masses:
            arm = q[free[j]] @ self.first_moment[free[j]]  # kg m
            ag = float(arm @ g_vec)
            energy -= ag
            force[j, 3:] = (arm[1] * g_vec[2] - arm[2] * g_vec[1], arm[2] * g_vec[0] - arm[0] * g_vec[2],
                            arm[0] * g_vec[1] - arm[1] * g_vec[0])
            # d(a x g)/dtheta = [g]x [a]x = a g^T - (a.g) I; the residual is internal - external
            stiff[6 * j + 3:6 * j + 6, 6 * j + 3:6 * j + 6] = ag * np.eye(3) - np.outer(arm, g_vec)
        return energy, force.ravel(), stiff


def _master_forces(x1, q1, x2, q2, off1, off2, mat: ElementMaterial):
    """Element energy and forces transformed to the masters' DOF (12, ...)."""
    a1 = np.einsum("ij...,j...->i...", q1, np.broadcast_to(off1, x1.shape))
    a2 = np.einsum("ij...,j...->i...", q2, np.broadcast_to(off2, x2.shape))
    energy, f = element_energy_forces(x1 + a1, q1, x2 + a2, q2, mat)
    f[3:6] += cross(a1, f[0:3])
    f[9:12] += cross(a2, f[6:9])
    return energy, f


def _perturbations() -> tuple[np.ndarray, np.ndarray]:
    """Batch of 13 master perturbations: none, then +h on each of the 12 element DOF.

    Returns shift (3, 13, 2) in m and rotations (13, 2, 3, 3)."""
    shift = np.zeros((3, 13, 2))
    rot = np.tile(np.eye(3), (13, 2, 1, 1))
    for k in range(12):
        end, comp = divmod(k, 6)
        if comp < 3:
            shift[comp, 1 + k, end] = _H_X
        else:
            v = np.zeros(3)
            v[comp - 3] = _H_R
            rot[1 + k, end] = exp_so3(v)
    return shift, rot
