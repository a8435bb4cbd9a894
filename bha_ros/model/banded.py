"""Banded LU with partial pivoting, compiled (numba): the linear solves of the models' steps.

Storage of an (n, n) matrix with half bandwidth h (zero for |i - j| > h): an (n, 3 h + 1)
array with entry (i, j) at [i, j - i + h], the columns beyond 2 h being room for the fill
of the row swaps. A factorisation costs n h^2 instead of n^3, a solve n h.
`AVAILABLE` is False without numba (the callers then use their numpy paths).
"""
from __future__ import annotations

import numpy as np

try:
    import numba
    AVAILABLE = True
except ImportError:  # numba is optional: the numpy implementations are the fallback
    AVAILABLE = False


def njit(**options):
    """numba.njit(**options); without numba a decorator that leaves the function as it is."""
    return numba.njit(**options) if AVAILABLE else (lambda f: f)


@njit(inline="always", cache=True)
def row_dot(a, i, vec, half):
    """Row i of the banded a (half bandwidth `half`, at most 2 half + 1 entries) times vec."""
    acc = 0.0
    for j in range(max(0, i - half), min(vec.shape[0], i + half + 1)):
        acc += a[i, j - i + half] * vec[j]
    return acc


@njit(cache=True)
def band_factor(a, piv, half):
    """LU factorisation with partial pivoting of the banded a (storage of the module
    docstring), in place: U in the band, the multipliers of column k below its diagonal,
    piv[k] the row swapped with row k. The operations of dense Gaussian elimination minus
    those on entries known to be zero, so the same result at n half^2 cost."""
    n = a.shape[0]
    # reach[i]: last column of row i that may be non-zero (i + half, more after swaps and
    # the fill they bring): the eliminations skip the known zeros beyond it
    reach = np.empty(n, dtype=np.int64)
    for i in range(n):
        reach[i] = min(n - 1, i + half)
    for k in range(n):
        last_row = min(n - 1, k + half)
        p = k
        big = abs(a[k, half])
        for i in range(k + 1, last_row + 1):
            if abs(a[i, k - i + half]) > big:
                big = abs(a[i, k - i + half])
                p = i
        piv[k] = p
        if p != k:
            last_col = max(reach[k], reach[p])
            for j in range(k, last_col + 1):
                a[k, j - k + half], a[p, j - p + half] = a[p, j - p + half], a[k, j - k + half]
            reach[k], reach[p] = reach[p], reach[k]
        pivot = a[k, half]
        last_col = reach[k]
        for i in range(k + 1, last_row + 1):
            f = a[i, k - i + half] / pivot
            a[i, k - i + half] = f
            if f != 0.0:
                for j in range(k + 1, last_col + 1):
                    a[i, j - i + half] -= f * a[k, j - k + half]
                if last_col > reach[i]:
                    reach[i] = last_col


@njit(cache=True)
def band_solve(a, piv, rhs, half):
    """rhs <- A^-1 rhs with the factors of band_factor (the same swaps and eliminations
    replayed on rhs, then back substitution with U)."""
    n = rhs.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            rhs[k], rhs[p] = rhs[p], rhs[k]
        for i in range(k + 1, min(n - 1, k + half) + 1):
            rhs[i] -= a[i, k - i + half] * rhs[k]
    for k in range(n - 1, -1, -1):
        acc = rhs[k]
        for j in range(k + 1, min(n - 1, k + 2 * half) + 1):
            acc -= a[k, j - k + half] * rhs[j]
        rhs[k] = acc / a[k, half]


def to_band(dense: np.ndarray, half: int) -> np.ndarray:
    """(n, n) numpy matrix -> banded storage (entries beyond the half bandwidth dropped)."""
    n = dense.shape[0]
    band = np.zeros((n, 3 * half + 1))
    for offset in range(-half, half + 1):
        rows = np.arange(max(0, -offset), min(n, n - offset))
        band[rows, offset + half] = dense[rows, rows + offset]
    return band


def half_bandwidth(*matrices: np.ndarray) -> int:
    """Largest |i - j| of a non-zero entry of any of these (n, n) matrices."""
    rows, cols = np.nonzero(np.any([m != 0.0 for m in matrices], axis=0))
    return int(np.abs(rows - cols).max(initial=0))


def from_band(band: np.ndarray, half: int) -> np.ndarray:
    """Banded storage -> (n, n) numpy matrix."""
    n = band.shape[0]
    dense = np.zeros((n, n))
    for offset in range(-half, half + 1):
        rows = np.arange(max(0, -offset), min(n, n - offset))
        dense[rows, rows + offset] = band[rows, offset + half]
    return dense


@njit(cache=True)
def band_cholesky(a, half):
    """Cholesky factor L (A = L L^T) of the symmetric banded a, in place in its lower band
    (columns 0..half of the storage); False if A is not positive definite (a is then
    partly overwritten). n half^2 / 2 operations, a quarter of band_factor's."""
    n = a.shape[0]
    for i in range(n):
        for j in range(max(0, i - half), i + 1):
            s = a[i, j - i + half]
            for k in range(max(0, i - half), j):
                s -= a[i, k - i + half] * a[j, k - j + half]
            if i == j:
                if not s > 0.0:
                    return False
                a[i, half] = np.sqrt(s)
            else:
                a[i, j - i + half] = s / a[j, half]
    return True


@njit(cache=True)
def cholesky_solve(a, rhs, half):
    """rhs <- A^-1 rhs with the factor of band_cholesky."""
    n = rhs.shape[0]
    for i in range(n):
        acc = rhs[i]
        for k in range(max(0, i - half), i):
            acc -= a[i, k - i + half] * rhs[k]
        rhs[i] = acc / a[i, half]
    for i in range(n - 1, -1, -1):
        acc = rhs[i]
        for k in range(i + 1, min(n, i + half + 1)):
            acc -= a[k, i - k + half] * rhs[k]
        rhs[i] = acc / a[i, half]
