"""Banded LU with (threshold) partial pivoting, compiled (numba): the linear solves of the
models' steps.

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
def _ix(i):
    """The index i (>= 0) as an unsigned integer: numba then leaves out its wraparound of
    negative indices, whose extra instructions in every access keep LLVM from vectorising
    the short loops over a row of the band (they took about twice as long with it)."""
    return np.uint64(i)


@njit(inline="always", cache=True)
def row_dot(a, i, vec, half):
    """Row i of the banded a (half bandwidth `half`, at most 2 half + 1 entries) times vec,
    as four partial sums: independent chains of additions, where one chain would wait on
    the latency of each addition (the sum's rounding differs from the sequential one's)."""
    lo = max(0, i - half)
    count = min(vec.shape[0], i + half + 1) - lo
    col, v = _ix(lo - i + half), _ix(lo)  # storage column and vec index of entry (i, lo)
    s0 = s1 = s2 = s3 = 0.0
    for b in range(count // 4):
        t = _ix(4 * b)
        s0 += a[i, col + t] * vec[v + t]
        s1 += a[i, col + t + _ix(1)] * vec[v + t + _ix(1)]
        s2 += a[i, col + t + _ix(2)] * vec[v + t + _ix(2)]
        s3 += a[i, col + t + _ix(3)] * vec[v + t + _ix(3)]
    for t in range(_ix(count // 4 * 4), _ix(count)):
        s0 += a[i, col + t] * vec[v + t]
    return (s0 + s1) + (s2 + s3)


@njit(cache=True)
def band_factor(a, piv, half, threshold=1.0):
    """LU factorisation with (threshold) partial pivoting of the banded a (storage of the
    module docstring, the fill columns zero), in place: U in the band, the multipliers of
    column k below its diagonal, piv[k] the row swapped with row k.

    Row k stays the pivot row of column k while |a_kk| >= threshold times the largest
    |a_ik| below it, else the row of that largest entry is swapped in: threshold 1 is
    classic partial pivoting; a smaller one (0.1 is the usual choice for sparse LU) bounds
    the multipliers by 1 / threshold and keeps the diagonal of a diagonally strong matrix,
    so that there are no swaps, no fill beyond the half bandwidth and half the work.
    The operations of dense Gaussian elimination with these pivots minus those on entries
    known to be zero (beyond the last non-zero of each row, and in rows whose multiplier is
    zero), so its result at n half^2 cost (the multipliers scaled by the pivot's
    reciprocal, as LAPACK's banded LU does)."""
    n = a.shape[0]
    # reach[i]: last column of row i that may be non-zero (its last non-zero within the
    # band, more after swaps and the fill of the eliminations): the eliminations skip the
    # known zeros beyond it
    reach = np.empty(n, dtype=np.int64)
    for i in range(n):
        last = min(n - 1, i + half)
        while last > i and a[i, _ix(last - i + half)] == 0.0:
            last -= 1
        reach[i] = last
    for k in range(n):
        last_row = min(n - 1, k + half)
        big = 0.0
        for i in range(k + 1, last_row + 1):
            big = max(big, abs(a[i, _ix(k - i + half)]))
        p = k
        if abs(a[k, half]) < threshold * big:  # the first row with the largest entry
            for i in range(k + 1, last_row + 1):
                if abs(a[i, _ix(k - i + half)]) == big:
                    p = i
                    break
        piv[k] = p
        if p != k:
            last_col = max(reach[k], reach[p])
            for j in range(k, last_col + 1):
                a[k, j - k + half], a[p, j - p + half] = a[p, j - p + half], a[k, j - k + half]
            reach[k], reach[p] = reach[p], reach[k]
        inv = 1.0 / a[k, half]
        last_col = reach[k]
        width = _ix(last_col - k)
        for i in range(k + 1, last_row + 1):
            col = _ix(k - i + half)  # entry (i, k); (i, k + 1 + t) at col + 1 + t
            f = a[i, col]
            if f != 0.0:
                f *= inv
                a[i, col] = f
                for t in range(width):
                    a[i, col + _ix(1) + t] -= f * a[k, _ix(half + 1) + t]
                if last_col > reach[i]:
                    reach[i] = last_col


@njit(cache=True)
def band_solve(a, piv, rhs, half):
    """rhs <- A^-1 rhs with the factors of band_factor (the same swaps and eliminations
    replayed on rhs, then back substitution with U, column by column: independent updates
    instead of one chain of dependent additions per row). Without swaps U has no entries
    beyond the half bandwidth, and the back substitution skips those columns."""
    n = rhs.shape[0]
    upper = half
    for k in range(n):
        p = piv[k]
        if p != k:
            upper = 2 * half
            rhs[k], rhs[p] = rhs[p], rhs[k]
        rk = rhs[k]
        for i in range(k + 1, min(n - 1, k + half) + 1):
            rhs[i] -= a[i, _ix(k - i + half)] * rk
    for k in range(n - 1, -1, -1):
        xk = rhs[k] / a[k, half]
        rhs[k] = xk
        for i in range(max(0, k - upper), k):
            rhs[i] -= a[i, _ix(k - i + half)] * xk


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
