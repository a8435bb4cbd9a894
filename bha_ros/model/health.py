"""Numerical health of the models: the loads they take and the states they may return.

A model never hands out a state that is not finite or lies outside the bounds it states
(strains, slopes or curvatures, node speeds): such a step or solve raises NumericalFault
instead and the model keeps its last good state, so a caller (the simulator node, the CLI)
stops on a clear message rather than passing NaN or an absurd shape on as a result.

Bellows pressures are gauge pressures, each finite, at least 0 and at most the model's
upper limit (the full model's hardware range; the paper model has none).

Tip wrenches are loads a hand or a gripped object can put on the arm; anything larger is
refused at the interface as a mistake, not integrated:
    |force| <= TIP_FORCE_LIMIT_N (100 N, twenty times the arm's weight),
    |moment| <= TIP_MOMENT_LIMIT_NM (10 N m, that force at 0.1 m).
"""
from __future__ import annotations

import math

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.names import BELLOWS_NAMES, CHANNEL_NAMES, END_EFFECTOR_NAMES

TIP_FORCE_LIMIT_N = 100.0
TIP_MOMENT_LIMIT_NM = 10.0
_WRENCH_NAMES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
_SIX = (len(BELLOWS_NAMES),)
_SMALL_BLOCK = 600  # values (100 steps): a block up to this size is checked as Python floats


class NumericalFault(BhaError):
    """A step or solve produced a state that is not finite or outside the model's bounds;
    the message names the quantity, its value and the bound. The model's state is the last
    good one; `reset` starts again."""


def check_pressures(pressures_pa, high_pa: float = math.inf, copy: bool = False) -> np.ndarray:
    """The six bellows pressures (order BELLOWS_NAMES) as a (6,) float array, Pa gauge: a
    new one if `copy` (to keep it), else the given array itself if it is one.

    Raises:
        BhaError: not 6 numbers, or a value not finite, below 0 or above high_pa: with a
            finite high_pa the message names the first such bellows, its value and the
            range, else it lists the values.
    """
    try:
        p = np.array(pressures_pa, dtype=float) if copy else np.asarray(pressures_pa, dtype=float)
    except (TypeError, ValueError):
        raise BhaError(f"pressures must be 6 numbers in Pa, got {pressures_pa!r}") from None
    if p.shape != _SIX:
        p = p.reshape(-1)
        if p.shape != _SIX:
            raise BhaError(f"pressures must be {len(BELLOWS_NAMES)} values (order {', '.join(BELLOWS_NAMES)}), "
                           f"got {p.size}")
    values = p.tolist()  # six Python floats: checked faster than by numpy reductions
    if (min(values) >= 0.0 and (high_pa == math.inf or max(values) <= high_pa)
            and math.isfinite(sum(values))):  # the sum is NaN or inf if a value is
        return p
    if not math.isfinite(high_pa):
        raise BhaError(f"pressures must be finite gauge pressures >= 0 Pa, got {values}")
    for name, value in zip(BELLOWS_NAMES, values):
        if not (math.isfinite(value) and 0.0 <= value <= high_pa):
            raise BhaError(f"pressure of {name} is {value:g} Pa; allowed: 0 to {high_pa:g} Pa gauge")
    return p  # only a sum beyond the float range got here: every value is allowed


def check_pressure_block(pressures_pa, high_pa: float = math.inf) -> np.ndarray:
    """(steps, 6) pressures as a new float array, each row checked as check_pressures does.

    Raises:
        BhaError: not a non-empty (steps, 6) array of numbers, or a row check_pressures refuses.
    """
    try:
        p = np.array(pressures_pa, dtype=float)
    except (TypeError, ValueError):
        raise BhaError(f"pressures must be (steps, {len(BELLOWS_NAMES)}) numbers in Pa, got {pressures_pa!r}") from None
    if p.ndim != 2 or p.shape[1] != len(BELLOWS_NAMES) or len(p) == 0:
        raise BhaError(f"pressures must be (steps, {len(BELLOWS_NAMES)}) values in Pa, got shape {p.shape}")
    if p.size <= _SMALL_BLOCK:  # as Python floats: faster than numpy's reductions on a small block
        values = p.ravel().tolist()
        allowed = (min(values) >= 0.0 and (high_pa == math.inf or max(values) <= high_pa)
                   and math.isfinite(sum(values)))
    else:
        allowed = p.min() >= 0.0 and p.max() <= high_pa and math.isfinite(p.sum())
    if not allowed:
        for row in p:
            check_pressures(row, high_pa)  # raises, naming the values
    return p


def check_channels(pressures_pa, high_pa: float) -> tuple[np.ndarray, np.ndarray]:
    """Pressures of the six bellows or of all eight channels (order CHANNEL_NAMES), Pa gauge:
    the (6,) bellows pressures (as check_pressures gives them) and a new (2,) array of the
    rotation and gripper channels (zeros if six were given).

    Raises:
        BhaError: not 6 or 8 numbers, or a value not finite, below 0 or above high_pa (the
            message names the channel, its value and the range).
    """
    try:
        p = np.asarray(pressures_pa, dtype=float)
    except (TypeError, ValueError):
        raise BhaError(f"pressures must be 6 or 8 numbers in Pa, got {pressures_pa!r}") from None
    if p.size == len(BELLOWS_NAMES):
        return check_pressures(p, high_pa), np.zeros(len(END_EFFECTOR_NAMES))
    if p.size != len(CHANNEL_NAMES):
        raise BhaError(f"pressures must be {len(BELLOWS_NAMES)} values (the bellows) or {len(CHANNEL_NAMES)} "
                       f"(order {', '.join(CHANNEL_NAMES)}), got {p.size}")
    p = p.reshape(-1)
    return check_pressures(p[:len(BELLOWS_NAMES)], high_pa), _check_end_effector(p[len(BELLOWS_NAMES):], high_pa)


def check_channel_block(pressures_pa, high_pa: float) -> tuple[np.ndarray, np.ndarray]:
    """(steps, 6) or (steps, 8) pressures (order CHANNEL_NAMES) as new arrays: the (steps, 6)
    bellows block (check_pressure_block) and the (steps, 2) rotation and gripper block (zeros
    for six columns).

    Raises:
        BhaError: not a non-empty (steps, 6) or (steps, 8) array of allowed pressures.
    """
    try:
        p = np.array(pressures_pa, dtype=float)
    except (TypeError, ValueError):
        raise BhaError(f"pressures must be (steps, 6 or 8) numbers in Pa, got {pressures_pa!r}") from None
    n_b = len(BELLOWS_NAMES)
    if p.ndim == 2 and p.shape[1] == len(CHANNEL_NAMES) and len(p) > 0:
        ends = np.ascontiguousarray(p[:, n_b:])
        for row in ends:
            _check_end_effector(row, high_pa)
        return check_pressure_block(p[:, :n_b], high_pa), ends
    if p.ndim == 2 and p.shape[1] != n_b:
        raise BhaError(f"pressures must be (steps, {n_b}) or (steps, {len(CHANNEL_NAMES)}) values in Pa "
                       f"(order {', '.join(CHANNEL_NAMES)}), got shape {p.shape}")
    bellows = check_pressure_block(p, high_pa)
    return bellows, np.zeros((len(bellows), len(END_EFFECTOR_NAMES)))


def _check_end_effector(values: np.ndarray, high_pa: float) -> np.ndarray:
    """The rotation and gripper pressures as a new (2,) array, each finite and in 0..high_pa."""
    for name, value in zip(END_EFFECTOR_NAMES, values.tolist()):
        if not (math.isfinite(value) and 0.0 <= value <= high_pa):
            raise BhaError(f"pressure of {name} is {value:g} Pa; allowed: 0 to {high_pa:g} Pa gauge")
    return np.array(values, dtype=float)


def check_tip_wrench(tip_wrench) -> np.ndarray:
    """The wrench as a (6,) float array (force N, moment N m).

    Raises:
        BhaError: not 6 finite numbers, or the force or moment is above its limit.
    """
    try:
        w = np.asarray(tip_wrench, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise BhaError(f"tip wrench must be 6 numbers (force N, moment N m), got {tip_wrench!r}") from None
    if w.shape != (6,):
        raise BhaError(f"tip wrench must be 6 numbers ({', '.join(_WRENCH_NAMES)}), got {w.size}")
    for name, value in zip(_WRENCH_NAMES, w):
        if not math.isfinite(value):
            raise BhaError(f"tip wrench {name} is {value}; it must be a finite number")
    force, moment = math.hypot(*w[:3]), math.hypot(*w[3:])
    if force > TIP_FORCE_LIMIT_N:
        raise BhaError(f"tip force of {force:.4g} N not allowed: at most {TIP_FORCE_LIMIT_N:g} N")
    if moment > TIP_MOMENT_LIMIT_NM:
        raise BhaError(f"tip moment of {moment:.4g} N m not allowed: at most {TIP_MOMENT_LIMIT_NM:g} N m")
    return w


def check_finite(what: str, **arrays: np.ndarray) -> None:
    """Raise NumericalFault naming the first array (keyword name) with a NaN or infinity."""
    for name, values in arrays.items():
        if not np.isfinite(values).all():
            raise NumericalFault(f"{what}: {name.replace('_', ' ')} not finite (NaN or infinity); "
                                 f"state discarded")


def check_bound(what: str, quantity: str, value: float, low: float, high: float, unit: str) -> None:
    """Raise NumericalFault if value is outside [low, high] (or NaN)."""
    if not low <= value <= high:
        unit = f" {unit}" if unit else ""
        raise NumericalFault(f"{what}: {quantity} of {value:.4g}{unit} outside the model's bounds "
                             f"[{low:g}, {high:g}]{unit}; state discarded")
