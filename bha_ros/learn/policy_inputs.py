"""What a node that runs a policy keeps of its inputs, and the set-point the policy gives.

The controller node with a `policy` file subscribes the pots, the pressure read-back, the
measured tip and the target; this holds the newest of each (with its time) and builds the
observation the policy was trained on (bha_ros.learn.observation: the same 27 values as the
environments' "sensors" source):

    pot_lengths_m   the newest string_pots lengths, m (channel order)
    pressures       the newest read-back (pressure_readback in simulation, the gateway's
                    `pressure` on the CAN backend) / the policy's max_pressure_pa
    tip_m           the measured tip (tip_estimate, or the controller's feedback topic), m
    target_m        the newest tip_target, m, base frame
    setpoint        the set-point this node last sent / max_pressure_pa (the gateway keeps a
                    refused one's predecessor; a tanh policy stays in range, so what it sent
                    is what is in force while it owns the arm); zeros at start and after a
                    pause (the gateway's vented start)
"""
from __future__ import annotations

import numpy as np

from bha_ros.learn.observation import assemble
from bha_ros.learn.policy import PolicyLaw

INPUTS = ("string_pots", "pressures", "tip", "target")


class PolicyInputs:
    """The newest inputs and the policy's set-point from them.

    Args:
        law: the policy (PolicyLaw on "sensors").
        channels: how many channels (6).
        max_age_s: an input older than this stops the output (the controller's
            feedback_timeout); the target never ages.
    """

    def __init__(self, law: PolicyLaw, channels: int, max_age_s: float) -> None:
        self.law = law
        self.max_pressure_pa = float(law.policy.max_pressure_pa)
        self.max_age_s = float(max_age_s)
        self.channels = channels
        self._values: dict[str, np.ndarray] = {}
        self._times: dict[str, float] = {}
        self.last_setpoint_pa = np.zeros(channels)

    def offer(self, name: str, time_s: float, value: np.ndarray) -> None:
        """The newest `name` (one of INPUTS) at `time_s` (the node's clock, s)."""
        if name not in INPUTS:
            raise ValueError(f"input {name!r}: allowed {', '.join(INPUTS)}")
        self._values[name] = np.asarray(value, dtype=float).copy()
        self._times[name] = float(time_s)

    def reset(self) -> None:
        """Forget the set-point sent (paused, disabled: the next one starts from the vent)."""
        self.last_setpoint_pa = np.zeros(self.channels)

    def missing(self, now_s: float) -> str | None:
        """Why no set-point can be computed now (an input never seen or too old), else None."""
        for name in INPUTS:
            if name not in self._values:
                return f"no {name} yet"
            age = now_s - self._times[name]
            if name != "target" and age > self.max_age_s:
                return f"{name} {age:.2f} s old (> {self.max_age_s:g} s)"
        return None

    def setpoint(self) -> np.ndarray:
        """The policy's set-point (Pa, channel order) on the newest inputs; call when
        `missing` is None. It becomes the observation's `setpoint` of the next call."""
        v = self._values
        obs = assemble(v["string_pots"], v["pressures"], v["tip"], v["target"], self.last_setpoint_pa,
                       self.max_pressure_pa)
        self.last_setpoint_pa = self.law(obs)
        return self.last_setpoint_pa.copy()
