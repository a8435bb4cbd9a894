"""An ArmModel seen as the controller's TipModel (static tip and its pressure Jacobian)."""
from __future__ import annotations

import numpy as np

from bha_ros.model.interface import ArmModel

# Finite-difference step for models without an analytic Jacobian, Pa (1 mbar: far above
# solver noise, far below the pressure scale of a bend).
_FD_STEP_PA = 100.0


class ArmTipModel:
    """Wraps an ArmModel; static solves are warm-started by the model itself."""

    def __init__(self, model: ArmModel, tip_wrench: np.ndarray | None = None) -> None:
        self.model = model
        self.tip_wrench = np.zeros(6) if tip_wrench is None else np.asarray(tip_wrench, float)

    def static_tip(self, pressures_pa: np.ndarray) -> np.ndarray:
        return self.model.static(np.asarray(pressures_pa, float), self.tip_wrench).tip_position_m.copy()

    def tip_jacobian(self, pressures_pa: np.ndarray) -> np.ndarray:
        analytic = getattr(self.model, "tip_jacobian", None)
        if analytic is not None:
            return np.asarray(analytic(np.asarray(pressures_pa, float)), float)
        p = np.asarray(pressures_pa, float)
        base = self.static_tip(p)
        cols = []
        for i in range(p.size):
            q = p.copy()
            q[i] += _FD_STEP_PA
            cols.append((self.static_tip(q) - base) / _FD_STEP_PA)
        return np.array(cols).T
