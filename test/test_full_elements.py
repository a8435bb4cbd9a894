"""The corotational element and the structure assembly: forces are the exact gradient of
the energy, the energy is objective (unchanged by rigid motions), the compiled kernel
reproduces the numpy implementation, and the tangent is the derivative of the residual."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.model.build import build_model
from bha_ros.model.full import element_kernel, kernel
from bha_ros.model.full.corotational import ElementMaterial, element_energy_forces
from bha_ros.model.full.rotations import exp_so3, log_so3, matrix_to_quaternion, quaternion_to_matrix

RNG = np.random.default_rng(7)
N = 6


def _random_elements():
    x1 = RNG.normal(size=(3, N)) * 0.01
    x2 = x1 + np.array([[0.0], [0.0], [0.03]]) + RNG.normal(size=(3, N)) * 0.01
    r1 = np.transpose(exp_so3(RNG.normal(size=(N, 3)) * 0.6), (1, 2, 0))
    r2 = np.transpose(exp_so3(RNG.normal(size=(N, 3)) * 0.6), (1, 2, 0))
    mat = ElementMaterial(l0=np.full(N, 0.03), ei=np.full(N, 0.0135), gj=np.full(N, 0.0097),
                          ea=np.full(N, 557.0), eps_rest=np.linspace(0.0, 0.9, N), n_stiff=np.linspace(0, 5, N))
    return x1, r1, x2, r2, mat


def test_forces_are_the_gradient_of_the_energy():
    x1, r1, x2, r2, mat = _random_elements()
    energy, forces = element_energy_forces(x1, r1, x2, r2, mat)
    h = 1e-6
    for k in range(12):
        end, comp = divmod(k, 6)
        num = 0.0
        for sign in (1.0, -1.0):
            d = np.zeros(3)
            d[comp % 3] = sign * h
            a = [x1, r1, x2, r2]
            if comp < 3:
                a[2 * end] = a[2 * end] + d[:, None]
            else:
                a[2 * end + 1] = np.einsum("ij,jkn->ikn", exp_so3(d), a[2 * end + 1])
            num = num + sign * element_energy_forces(*a, mat)[0] / (2 * h)
        assert np.abs(forces[k] - num).max() < 1e-7 * np.abs(forces).max()


def test_energy_is_unchanged_by_a_rigid_motion():
    x1, r1, x2, r2, mat = _random_elements()
    # the paper's stiffening term is measured against the fixed base axis on purpose (as in
    # the paper), so objectivity holds for the elastic part: switch that term off
    mat = mat._replace(n_stiff=np.zeros(N))
    energy, forces = element_energy_forces(x1, r1, x2, r2, mat)
    rot = exp_so3(np.array([0.4, -1.1, 2.0]))
    shift = np.array([[0.3], [-0.2], [0.5]])
    moved = element_energy_forces(rot @ x1 + shift, np.einsum("ij,jkn->ikn", rot, r1),
                                  rot @ x2 + shift, np.einsum("ij,jkn->ikn", rot, r2), mat)
    assert np.allclose(moved[0], energy, rtol=1e-12, atol=1e-15)
    for block in range(4):  # forces and moments rotate with the body
        assert np.allclose(moved[1][3 * block:3 * block + 3], rot @ forces[3 * block:3 * block + 3],
                           rtol=1e-10, atol=1e-12 * np.abs(forces).max())
    total_force = forces[0:3] + forces[6:9]
    assert np.abs(total_force).max() < 1e-10 * np.abs(forces).max()  # self-equilibrated


def _large_rotation_element(rng):
    """Master positions, rotations and plate offsets of one element, stretched and bent
    far from the straight state: the master frames turned by up to about 3 rad, the end
    tangents by up to about 100 degrees against each other and against the chord."""
    q1 = exp_so3(rng.normal(size=3) * 1.5)
    q2 = exp_so3(rng.normal(size=3) * 0.6) @ q1
    d1, d2 = rng.normal(size=3) * 0.02, rng.normal(size=3) * 0.02
    xm1 = rng.normal(size=3) * 0.05
    chord = q1[:, 2] * 0.03 * rng.uniform(0.6, 1.6) + rng.normal(size=3) * 0.01
    return xm1, q1, d1, xm1 + q1 @ d1 + chord - q2 @ d2, q2, d2


def test_analytic_element_tangent_is_the_derivative_of_the_forces():
    """The closed-form element tangent (element_kernel.element_tangent) against central
    differences of the element's master forces, over 40 random states with large
    rotations, plate offsets, pressure strain and stiffening tension."""
    rng = np.random.default_rng(11)
    mat = ElementMaterial(l0=np.array([0.03]), ei=np.array([0.0135]), gj=np.array([0.0097]),
                          ea=np.array([557.0]), eps_rest=np.array([0.4]), n_stiff=np.array([3.0]))
    work = (np.empty((5, 12)), np.empty((4, 12)), np.empty((11, 3, 3)), np.empty((3, 3, 12)))

    def forces(xm1, q1, d1, xm2, q2, d2):
        f = np.empty(12)
        element_kernel.element_master(xm1, q1, d1, xm2, q2, d2, mat, 0, f)
        return f

    h = 1e-6
    for _ in range(40):
        xm1, q1, d1, xm2, q2, d2 = _large_rotation_element(rng)
        f, k = np.empty(12), np.empty((12, 12))
        element_kernel.element_tangent(xm1, q1, d1, xm2, q2, d2, mat, 0, f, k, *work)
        reference = forces(xm1, q1, d1, xm2, q2, d2)
        assert np.abs(f - reference).max() < 1e-12 * np.abs(reference).max()
        numeric = np.empty((12, 12))
        for j in range(12):
            end, comp = divmod(j, 6)
            side = []
            for sign in (1.0, -1.0):
                a = [xm1.copy(), q1, d1, xm2.copy(), q2, d2]
                if comp < 3:
                    a[3 * end][comp] += sign * h
                else:
                    turn = np.zeros(3)
                    turn[comp - 3] = sign * h
                    a[3 * end + 1] = exp_so3(turn) @ a[3 * end + 1]
                side.append(forces(*a))
            numeric[:, j] = (side[0] - side[1]) / (2 * h)
        # central differences are good to about 1e-8 of the largest entry here
        assert np.abs(k - numeric).max() < 1e-6 * np.abs(numeric).max()


def _arm_state(model):
    st = model.structure
    x, q = st.reference()
    return st.update(x, q, RNG.normal(size=st.ndof) * 0.02)


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed: only the numpy path exists")
def test_compiled_kernel_reproduces_the_numpy_implementation():
    model = build_model("config/arm.yaml")
    st = model.structure
    x, q = _arm_state(model)
    mat = model.material(np.array([1.0, 0.3, 0.0, 0.5, 0.0, 1.2]) * 1e5)
    fast = st.internal(x, q, mat, True)
    st.compiled = False
    try:
        slow = st.internal(x, q, mat, True)
        slow_update = st.update(x, q, np.full(st.ndof, 0.1))
        slow_mass = st.mass_matrix(x, q)
    finally:
        st.compiled = True
    assert fast[0] == pytest.approx(slow[0], rel=1e-12)
    assert np.abs(fast[1] - slow[1]).max() < 1e-12 * np.abs(slow[1]).max()
    # the compiled tangent is the closed form, the numpy one a forward difference (error
    # about 1e-6 of the largest entry at this state)
    assert np.abs(fast[2] - slow[2]).max() < 3e-6 * np.abs(slow[2]).max()
    fast_update = st.update(x, q, np.full(st.ndof, 0.1))
    assert np.abs(fast_update[1] - slow_update[1]).max() < 1e-14
    assert np.abs(st.mass_matrix(x, q) - slow_mass).max() < 1e-15


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed: only the numpy path exists")
def test_banded_consistent_mass_correction_is_the_numpy_one_at_large_rotations():
    """The closed-form consistent-minus-lumped mass of the compiled kernel, in the banded
    storage the time step uses, against the numpy T^T blk T per element."""
    model = build_model("config/arm.yaml")
    st = model.structure
    x, q = st.update(*st.reference(), RNG.normal(size=st.ndof) * 0.3)
    band = np.zeros((st.ndof, 3 * st.half_band + 1))
    kernel.consistent_correction(band, x, q, st.kernel_mesh, st.kernel_inertia.element_mass, st.half_band)
    ref = st._assemble_matrix(np.transpose(st._consistent_correction(x, q), (1, 2, 0)))
    assert np.abs(band - st.to_band(ref)).max() < 1e-14 * np.abs(ref).max()
    assert np.array_equal(st.from_band(st.to_band(ref)), ref)  # nothing outside the band


def test_tangent_is_the_derivative_of_the_residual_with_gravity_and_end_effector():
    model = build_model("config/arm.yaml")
    x, q = _arm_state(model)
    wrench = np.array([0.4, -0.2, 0.3, 0.0, 0.0, 0.0])
    evaluate = model._evaluate(np.array([0.8, 0.0, 0.2, 0.0, 1.1, 0.4]) * 1e5, wrench, 1.0)
    _, r0, k = evaluate(x, q, True)
    n = model.structure.ndof
    numeric = np.empty((n, n))
    h = 1e-6
    for j in range(n):
        d = np.zeros(n)
        d[j] = h
        plus = evaluate(*model.structure.update(x, q, d), False)[1]
        minus = evaluate(*model.structure.update(x, q, -d), False)[1]
        numeric[:, j] = (plus - minus) / (2 * h)
    assert np.abs(k - numeric).max() < 1e-5 * np.abs(k).max()


def test_rotation_maps_round_trip_including_near_zero_and_near_pi():
    vectors = np.vstack([RNG.normal(size=(50, 3)) * 1.5, [[1e-10, 0, 0], [0, 0, 0], [np.pi - 1e-9, 0, 0]]])
    rot = exp_so3(vectors)
    assert np.abs(np.einsum("nij,nkj->nik", rot, rot) - np.eye(3)).max() < 1e-14
    assert np.abs(quaternion_to_matrix(matrix_to_quaternion(rot)) - rot).max() < 1e-14
    assert np.abs(exp_so3(log_so3(rot)) - rot).max() < 1e-12
    small = log_so3(exp_so3(np.array([1e-9, -2e-9, 3e-9])))
    assert np.allclose(small, [1e-9, -2e-9, 3e-9], rtol=1e-6, atol=0)


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed: only the numpy path exists")
def test_banded_lu_solves_like_dense_elimination_and_the_storage_round_trips():
    st = build_model("config/arm.yaml").structure
    n, half = st.ndof, st.half_band
    near = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) <= half
    dense = np.where(near, RNG.normal(size=(n, n)), 0.0) + 4.0 * np.eye(n)
    band = st.to_band(dense)
    assert np.array_equal(st.from_band(band), dense)
    rhs = RNG.normal(size=n)
    piv = np.empty(n, dtype=np.int64)
    kernel.band_factor(band, piv, half)
    x = rhs.copy()
    kernel.band_solve(band, piv, x, half)
    assert np.abs(dense @ x - rhs).max() < 1e-12 * np.abs(rhs).max()
    assert np.any(piv != np.arange(n))  # the pivoting was exercised
