"""A policy file (a small MLP as numpy arrays in an .npz) and the control law it defines.

File format, version 1 (every array named; `np.load(allow_pickle=False)` reads it):

    format               str   "bha_ros.mlp_policy/1"
    observation_layout   str   the observation's fields and sizes, bha_ros.learn.observation.LAYOUT
    observation_source   str   "sensors" or "truth": what it was trained on
    action_unit          str   "normalised" (-1..1 -> 0..max_pressure_pa) or "pa"
    max_pressure_pa      float the pressure the normalised action's 1 stands for, Pa
    activation           str   hidden layers: "tanh", "relu" or "identity"
    output_activation    str   the last layer: the same choices
    obs_mean, obs_std    (n_obs,) the input is (obs - obs_mean) / obs_std (std > 0)
    W0, b0, W1, b1, ...  layer k: h = act(W_k @ h + b_k), W_k (out, in), b_k (out,);
                         W0 takes n_obs inputs, the last layer gives 6 outputs
    control_period_s     float (optional, default 0.01) the period it was trained to act at,
                         s: the environment's dt_s x steps_per_action; a node runs it at that

The law: observation (n_obs,) -> action (6,) -> set-point (Pa, channel order s1_b1..s2_b3).
The set-point goes to the gateway like any controller's: its check refuses values outside
0..max_pressure (then the last valid set-point stays in force), so a policy whose output is
not bounded (output_activation "identity") can be refused there; "tanh" keeps it inside.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bha_ros.errors import BhaError
from bha_ros.learn import observation
from bha_ros.learn.episode import ACTION_UNITS, setpoint_pa

FORMAT = "bha_ros.mlp_policy/1"
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "tanh": np.tanh, "relu": lambda x: np.maximum(x, 0.0), "identity": lambda x: x}
# The environments' default: one 10 ms model step per action.
DEFAULT_CONTROL_PERIOD_S = 0.01
_STRINGS = ("format", "observation_layout", "observation_source", "action_unit", "activation", "output_activation")


class PolicyFileError(BhaError):
    """A policy file that cannot be used (the message names the file and what is wrong)."""


@dataclass(frozen=True)
class MlpPolicy:
    """The contents of a policy file (module docstring)."""

    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]
    activation: str
    output_activation: str
    obs_mean: np.ndarray
    obs_std: np.ndarray
    observation_source: str
    action_unit: str
    max_pressure_pa: float
    observation_layout: str = observation.LAYOUT
    control_period_s: float = DEFAULT_CONTROL_PERIOD_S
    where: str = field(default="policy", compare=False)  # the file, for error messages

    def __post_init__(self) -> None:
        check_policy(self, self.where)

    def action(self, obs: np.ndarray) -> np.ndarray:
        """The network's output (6,) for one observation."""
        h = (np.asarray(obs, dtype=float) - self.obs_mean) / self.obs_std
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = ACTIVATIONS[self.output_activation if k == last else self.activation](w @ h + b)
        return h


def check_policy(p: MlpPolicy, where: str) -> None:
    """Raise PolicyFileError (prefixed with `where`) unless `p` is a usable policy."""
    def fail(message: str) -> None:
        raise PolicyFileError(f"{where}: {message}")

    choices = (("activation", p.activation, ACTIVATIONS), ("output_activation", p.output_activation, ACTIVATIONS),
               ("observation_source", p.observation_source, observation.SOURCES),
               ("action_unit", p.action_unit, ACTION_UNITS))
    for name, value, allowed in choices:
        if value not in allowed:
            fail(f"{name} {value!r}; allowed: {', '.join(allowed)}")
    if not p.weights or len(p.weights) != len(p.biases):
        fail(f"{len(p.weights)} weight matrices and {len(p.biases)} bias vectors; need as many of each, at least one")
    n_obs = observation.SIZE
    for name, v in (("obs_mean", p.obs_mean), ("obs_std", p.obs_std)):
        if v.shape != (n_obs,) or not np.all(np.isfinite(v)):
            fail(f"{name} has shape {v.shape}; need ({n_obs},) finite values")
    if np.any(p.obs_std <= 0):
        fail(f"obs_std must be > 0, got {p.obs_std.min():g} at index {int(np.argmin(p.obs_std))}")
    inputs = n_obs
    last = len(p.weights) - 1
    for k, (w, b) in enumerate(zip(p.weights, p.biases)):
        if w.ndim != 2 or w.shape[1] != inputs or w.shape[0] < 1 or (k == last and w.shape[0] != 6):
            fail(f"W{k} has shape {w.shape}; need ({'6' if k == last else 'units'}, {inputs})")
        outputs = w.shape[0]
        if b.shape != (outputs,):
            fail(f"b{k} has shape {b.shape}; need ({outputs},)")
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
            fail(f"W{k} or b{k} holds values that are not finite")
        inputs = outputs
    if not (np.isfinite(p.max_pressure_pa) and p.max_pressure_pa > 0):
        fail(f"max_pressure_pa = {p.max_pressure_pa}: must be finite and > 0")
    if not (np.isfinite(p.control_period_s) and 0 < p.control_period_s <= 1.0):
        fail(f"control_period_s = {p.control_period_s}: must be finite, > 0 and <= 1 s")
    if p.observation_layout != observation.LAYOUT:
        fail(f"observation layout {p.observation_layout!r}; this suite's is {observation.LAYOUT!r}")


def save_policy(path: str | Path, p: MlpPolicy) -> None:
    """Write `p` as a policy file (format of the module docstring)."""
    arrays: dict[str, Any] = {
        "format": np.array(FORMAT), "observation_layout": np.array(p.observation_layout),
        "observation_source": np.array(p.observation_source), "action_unit": np.array(p.action_unit),
        "activation": np.array(p.activation), "output_activation": np.array(p.output_activation),
        "max_pressure_pa": np.array(float(p.max_pressure_pa)),
        "control_period_s": np.array(float(p.control_period_s)), "obs_mean": p.obs_mean, "obs_std": p.obs_std}
    for k, (w, b) in enumerate(zip(p.weights, p.biases)):
        arrays[f"W{k}"], arrays[f"b{k}"] = w, b
    with open(path, "wb") as f:
        np.savez(f, **arrays)  # a file object: np.savez would add ".npz" to a path without it


def load_policy(path: str | Path) -> MlpPolicy:
    """Read a policy file.

    Raises:
        PolicyFileError: not readable, not a policy file of this format, an array missing
            or of the wrong shape (names the file and the array).
    """
    where = str(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except FileNotFoundError:
        raise PolicyFileError(f"{where}: no such file") from None
    except (OSError, ValueError) as exc:
        raise PolicyFileError(f"{where}: not an .npz policy file ({exc})") from None
    for name in (*_STRINGS, "max_pressure_pa", "obs_mean", "obs_std", "W0", "b0"):
        if name not in arrays:
            raise PolicyFileError(f"{where}: missing array {name!r} (a policy file has {', '.join(_STRINGS)}, "
                                  f"max_pressure_pa, obs_mean, obs_std, W0, b0, ...)")
    strings = {}
    for name in _STRINGS:
        a = arrays[name]
        if a.shape != () or a.dtype.kind != "U":
            raise PolicyFileError(f"{where}: {name} must be a string, got {a.dtype} of shape {a.shape}")
        strings[name] = str(a)
    if strings["format"] != FORMAT:
        raise PolicyFileError(f"{where}: format {strings['format']!r}; this suite reads {FORMAT!r}")
    weights, biases = _layers(arrays, where)
    for name in ("max_pressure_pa", "control_period_s"):
        if name in arrays and (arrays[name].shape != () or arrays[name].dtype.kind not in "fi"):
            raise PolicyFileError(f"{where}: {name} must be one number")
    period = float(arrays["control_period_s"]) if "control_period_s" in arrays else DEFAULT_CONTROL_PERIOD_S
    return MlpPolicy(weights, biases, strings["activation"], strings["output_activation"],
                     _vector(arrays, "obs_mean", where), _vector(arrays, "obs_std", where),
                     strings["observation_source"], strings["action_unit"], float(arrays["max_pressure_pa"]),
                     strings["observation_layout"], period, where=where)


def _vector(arrays: dict[str, np.ndarray], name: str, where: str) -> np.ndarray:
    a = arrays[name]
    if a.dtype.kind not in "fi":
        raise PolicyFileError(f"{where}: {name} must hold numbers, got {a.dtype}")
    return a.astype(float)


def _layers(arrays: dict[str, np.ndarray], where: str) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    weights, biases = [], []
    k = 0
    while f"W{k}" in arrays:
        if f"b{k}" not in arrays:
            raise PolicyFileError(f"{where}: missing array 'b{k}' (W{k} has no bias)")
        weights.append(_vector(arrays, f"W{k}", where))
        biases.append(_vector(arrays, f"b{k}", where))
        k += 1
    extra = sorted(n for n in arrays if n[:1] in "Wb" and n[1:].isdigit() and int(n[1:]) >= k)
    if extra:
        raise PolicyFileError(f"{where}: array {extra[0]!r} after the last layer W{k - 1}, b{k - 1} (missing W{k}?)")
    return tuple(weights), tuple(biases)


class PolicyLaw:
    """Observation -> pressure set-point (Pa), by a policy.

    Args:
        policy: the policy (load_policy).
        expected_source: the observation the caller will give ("sensors" on the arm); a
            policy trained on the other is refused.
    """

    def __init__(self, policy: MlpPolicy, expected_source: str = "sensors") -> None:
        observation.check_source(expected_source)
        if policy.observation_source != expected_source:
            raise PolicyFileError(f"policy trained on observation {policy.observation_source!r}, "
                                  f"this loop gives {expected_source!r}")
        self.policy = policy

    def __call__(self, obs: Sequence[float] | np.ndarray) -> np.ndarray:
        """The set-point (6,) Pa for observation `obs` ((observation.SIZE,), the layout of
        bha_ros.learn.observation)."""
        o = np.asarray(obs, dtype=float)
        if o.shape != (observation.SIZE,) or not np.all(np.isfinite(o)):
            raise BhaError(f"observation must be {observation.SIZE} finite values ({observation.LAYOUT}), "
                           f"got shape {o.shape}")
        return setpoint_pa(self.policy.action(o), self.policy.action_unit, self.policy.max_pressure_pa)
