"""The air supply (pure): with the compressors on the valves reach their output; off, no
channel rises above the pressure it holds, exhausting still works, and the switch reads low."""
import numpy as np

from bha_ros.model.air_supply import AirSupply
from bha_ros.model.valves import ValveModel


def test_supply_off_holds_rising_channels_and_lets_falling_ones_exhaust():
    supply = AirSupply()
    assert not supply.supply_pressure_low
    valves = ValveModel(3, 0.05, 0.0)
    valves.reset(np.array([0.5e5, 0.5e5, 0.5e5]))
    command = np.array([1.0e5, 0.5e5, 0.0])
    held = valves.pressure_pa.copy()
    assert np.allclose(supply.limit(held, valves.step(command, 0.01)) > held, [True, False, False])
    supply.compressors_enabled = False
    assert supply.supply_pressure_low
    for _ in range(200):
        held = valves.pressure_pa.copy()
        valves.pressure_pa = supply.limit(held, valves.step(command, 0.01))
    start = 0.5e5 + (1.0e5 - 0.5e5) * (1 - np.exp(-0.01 / 0.05))
    assert valves.pressure_pa[0] == start                  # rose one step, then held
    assert valves.pressure_pa[1] == 0.5e5
    assert valves.pressure_pa[2] < 1.0                     # vented
    supply.compressors_enabled = True
    valves.pressure_pa = supply.limit(valves.pressure_pa, valves.step(command, 0.01))
    assert valves.pressure_pa[0] > start
