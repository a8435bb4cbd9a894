"""The compressed-air supply behind the valve terminal, as the simulator models it.

Known (hardware description): the compressors are on/off outputs of the LPC board, not of the
valve terminal; the board runs them only while they are enabled and its supply-pressure switch
reads low; the switch is a boolean. Assumed here: no reservoir dynamics - with the compressors
enabled the supply is at pressure and the switch reads high (not low); disabled, the supply is
gone at once and the switch reads low. Without supply a valve channel can hold or exhaust its
pressure but not raise it: set-points above the held pressure are not reached.
"""
from __future__ import annotations

import numpy as np


class AirSupply:
    """Compressors on or off; limits what the valves can reach.

    Args:
        compressors_enabled: the compressors' state at start (the hardware's default: on).
    """

    def __init__(self, compressors_enabled: bool = True) -> None:
        self.compressors_enabled = bool(compressors_enabled)

    @property
    def supply_pressure_low(self) -> bool:
        """The supply-pressure switch: True while the supply is not at pressure."""
        return not self.compressors_enabled

    def limit(self, held_pa: np.ndarray, reached_pa: np.ndarray) -> np.ndarray:
        """What the channels reach in a step: `reached_pa` (the valves' output with supply, Pa)
        where the supply is at pressure, else no channel above its `held_pa` (Pa)."""
        reached = np.asarray(reached_pa, float)
        if self.compressors_enabled:
            return reached
        return np.minimum(reached, np.asarray(held_pa, float))
