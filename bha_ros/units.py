"""Units and the hardware's limits, in one place.

Pressures are gauge pressures in Pa everywhere inside the package; bar is for people (CLI
arguments, log lines) and integer mbar is the CAN wire format. Rates of pressure change are
spelled ``..._pa_per_s`` in names. The valve terminal of the arm works up to 1.5 bar gauge:
no set-point above that may reach it, whatever a node's own (lower) limit is.
"""
from __future__ import annotations

PA_PER_BAR = 1e5
PA_PER_MBAR = 100.0

HARDWARE_MAX_PRESSURE_PA = 150_000.0  # 1.5 bar gauge: the valve terminal's working range
HARDWARE_MAX_PRESSURE_BAR = HARDWARE_MAX_PRESSURE_PA / PA_PER_BAR


def bar_to_pa(bar: float) -> float:
    """Pressure in Pa from bar."""
    return float(bar) * PA_PER_BAR
