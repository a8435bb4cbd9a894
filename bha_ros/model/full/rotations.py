"""Rotation helpers on (..., 3) rotation vectors and (..., 3, 3) matrices, vectorised.

Rotations are spatial: an increment dtheta (rad, base frame) updates R to exp(dtheta) R.
The maps use series branches near zero angle so that derivatives stay finite in the
straight reference state.
"""
from __future__ import annotations

import math

import numpy as np

_SMALL = 1e-4  # rad: below this the series branches are exact to double precision


def skew(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) cross-product matrix: skew(a) @ b == a x b."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def exp_so3(theta: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (rad): R = I + a [t]x + b (t t^T - |t|^2 I) with
    a = sin|t|/|t|, b = (1 - cos|t|)/|t|^2 (series near 0)."""
    theta = np.asarray(theta, dtype=float)
    angle2 = np.einsum("...i,...i->...", theta, theta)
    small = angle2 < _SMALL**2
    safe = np.sqrt(np.where(small, 1.0, angle2))
    a = np.where(small, 1.0 - angle2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - angle2 / 24.0, (1.0 - np.cos(safe)) / np.where(small, 1.0, angle2))
    out = (b[..., None, None] * theta[..., :, None]) * theta[..., None, :]
    diag = 1.0 - b * angle2
    at = a[..., None] * theta
    out[..., 0, 0] += diag
    out[..., 1, 1] += diag
    out[..., 2, 2] += diag
    out[..., 0, 1] -= at[..., 2]
    out[..., 1, 0] += at[..., 2]
    out[..., 0, 2] += at[..., 1]
    out[..., 2, 0] -= at[..., 1]
    out[..., 1, 2] -= at[..., 0]
    out[..., 2, 1] += at[..., 0]
    return out


def log_so3(rot: np.ndarray) -> np.ndarray:
    """Rotation vector (rad, angle in [0, pi]) of a rotation matrix."""
    rot = np.asarray(rot, dtype=float)
    return quaternion_to_rotvec(matrix_to_quaternion(rot))


def matrix_to_quaternion(rot: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 4) unit quaternion qx, qy, qz, qw with qw >= 0.

    Shepperd's method: of the four candidate formulas, each matrix uses the one with the
    largest divisor, for numerical stability. (Scalar loop: it is called on a few plates.)"""
    flat = np.asarray(rot, dtype=float).reshape(-1, 3, 3)
    out = np.empty((len(flat), 4))
    for n, m in enumerate(flat.tolist()):
        (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = m
        tr = a00 + a11 + a22
        big = max(tr, a00, a11, a22)
        s = 2.0 * math.sqrt(max(1.0 + 2.0 * big - tr, 1e-300))  # 4 |largest component|
        if big == tr:
            q = ((a21 - a12) / s, (a02 - a20) / s, (a10 - a01) / s, 0.25 * s)
        elif big == a00:
            q = (0.25 * s, (a01 + a10) / s, (a02 + a20) / s, (a21 - a12) / s)
        elif big == a11:
            q = ((a01 + a10) / s, 0.25 * s, (a12 + a21) / s, (a02 - a20) / s)
        else:
            q = ((a02 + a20) / s, (a12 + a21) / s, 0.25 * s, (a10 - a01) / s)
        norm = math.sqrt(sum(c * c for c in q))
        sign = 1.0 if q[3] >= 0.0 else -1.0
        out[n] = [sign * c / norm for c in q]
    return out.reshape(np.shape(rot)[:-2] + (4,))


def quaternion_to_rotvec(quat: np.ndarray) -> np.ndarray:
    """(..., 4) quaternion (qx, qy, qz, qw) -> (..., 3) rotation vector, rad."""
    quat = np.asarray(quat, dtype=float)
    if quat.shape == (4,):  # one quaternion (every snapshot's tip): scalar math is faster
        x, y, z, w = quat.tolist()
        if w < 0.0:
            x, y, z, w = -x, -y, -z, -w
        s = math.sqrt(x * x + y * y + z * z)
        factor = 2.0 / w if s < 1e-12 else 2.0 * math.atan2(s, w) / s
        return np.array([x * factor, y * factor, z * factor])
    quat = np.where(quat[..., 3:4] < 0, -quat, quat)
    vec = quat[..., :3]
    s = np.linalg.norm(vec, axis=-1)
    angle = 2.0 * np.arctan2(s, quat[..., 3])
    small = s < 1e-12
    factor = np.where(small, 2.0 / np.where(small, quat[..., 3], 1.0), angle / np.where(small, 1.0, s))
    return vec * factor[..., None]


def quaternion_to_matrix(quat: np.ndarray) -> np.ndarray:
    """(..., 4) quaternion (qx, qy, qz, qw) -> (..., 3, 3) rotation matrix."""
    q = np.asarray(quat, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - z * w)
    out[..., 0, 2] = 2 * (x * z + y * w)
    out[..., 1, 0] = 2 * (x * y + z * w)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - x * w)
    out[..., 2, 0] = 2 * (x * z - y * w)
    out[..., 2, 1] = 2 * (y * z + x * w)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out
