"""Banded LU with threshold pivoting (model/banded.py): the full model's step Jacobians
keep their diagonal pivots (no swaps) and solve as a dense solver does; a matrix whose
diagonal is too weak is pivoted and solves as well."""
from __future__ import annotations

import numpy as np
import pytest

from bha_ros.model import banded
from bha_ros.model.build import build_model
from bha_ros.model.full import kernel

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed: no banded LU")
RNG = np.random.default_rng(11)


def _step_jacobians(elements_per_bellows: int) -> tuple[list[np.ndarray], list[np.ndarray], float, int]:
    """The lead matrices (kernel.step_matrices, as hht_step builds them) and static tangents
    at states along a fast swing, banded, with alpha and the half bandwidth."""
    model = build_model("config/arm.yaml", elements_per_bellows=elements_per_bellows)
    model.reset()
    st, alpha = model.structure, model.params.hht_alpha
    settings = model._settings(model.dt_s)
    leads, tangents = [], []
    for k in range(1, 31):
        model.step(min(1.0, k * model.dt_s / 0.1) * np.array([1.5, 0.0, 0.0, 0.0, 1.5, 0.3]) * 1e5)
        if k % 10 == 0:
            s = model._dyn
            leads.append(kernel.step_matrices(tuple(s), st.kernel_inertia, st.kernel_mesh, settings)[2])
            tangents.append(s.tangent)
    return leads, tangents, alpha, st.half_band


@pytest.mark.parametrize("elements_per_bellows, swaps", [(3, False), (6, False), (24, True)])
def test_step_jacobians_keep_their_pivots_and_solve_as_dense_elimination(elements_per_bellows, swaps):
    """Up to the default mesh (6 elements per bellows) every diagonal pivot is at least a
    sixth of its column's largest entry: no swaps, no fill. The pivots of the rotations
    shrink with the element length: at 24 elements per bellows a few fall below the
    threshold and are swapped."""
    leads, tangents, alpha, half = _step_jacobians(elements_per_bellows)
    for lead, tangent in zip(leads, tangents):
        n = lead.shape[0]
        dense = banded.from_band(lead, half) + (1.0 + alpha) * banded.from_band(tangent, half)
        jac, piv = np.empty_like(lead), np.empty(n, dtype=np.int64)
        kernel._step_jacobian(jac, piv, lead, tangent, alpha, half)
        if swaps:
            assert 0 < np.sum(piv != np.arange(n)) < n // 10
        else:
            assert np.array_equal(piv, np.arange(n))
            assert not jac[:, 2 * half + 1:].any()  # no fill beyond the band
        rhs = RNG.normal(size=n)
        x = rhs.copy()
        banded.band_solve(jac, piv, x, half)
        ref = np.linalg.solve(dense, rhs)
        assert np.abs(x - ref).max() < 1e-10 * np.abs(ref).max()


def test_a_weak_diagonal_is_pivoted_and_solves_as_dense_elimination():
    n, half = 60, 5
    near = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) <= half
    dense = np.where(near, RNG.normal(size=(n, n)), 0.0)
    dense[np.arange(n), np.arange(n)] *= 0.02  # far below the largest entry of most columns
    dense[0, 0] = 0.0  # a zero pivot: the factorisation must swap
    band = banded.to_band(dense, half)
    piv = np.empty(n, dtype=np.int64)
    banded.band_factor(band, piv, half, 0.1)
    assert piv[0] != 0 and np.sum(piv != np.arange(n)) > 1
    rhs = RNG.normal(size=n)
    x = rhs.copy()
    banded.band_solve(band, piv, x, half)
    ref = np.linalg.solve(dense, rhs)
    assert np.abs(x - ref).max() < 1e-10 * np.abs(ref).max()
    assert np.abs(dense @ x - rhs).max() < 1e-12 * np.abs(dense).max() * np.abs(x).max()


def test_threshold_one_is_classic_partial_pivoting():
    """threshold 1 (the default) swaps in the column's largest entry wherever the diagonal
    is smaller, as dense Gaussian elimination with partial pivoting does."""
    n, half = 40, 4
    near = np.abs(np.subtract.outer(np.arange(n), np.arange(n))) <= half
    dense = np.where(near, RNG.normal(size=(n, n)), 0.0)
    band = banded.to_band(dense, half)
    piv = np.empty(n, dtype=np.int64)
    banded.band_factor(band, piv, half)
    work = dense.copy()
    for k in range(n):  # the same elimination, dense
        p = k + int(np.argmax(np.abs(work[k:, k])))
        assert piv[k] == p
        work[[k, p]] = work[[p, k]]
        work[k + 1:, k] /= work[k, k]
        work[k + 1:, k + 1:] -= np.outer(work[k + 1:, k], work[k, k + 1:])
    for offset in range(2 * half + 1):  # U, with the fill of the swaps
        rows = np.arange(n - offset)
        assert np.allclose(band[rows, half + offset], work[rows, rows + offset], rtol=1e-12, atol=1e-12)
