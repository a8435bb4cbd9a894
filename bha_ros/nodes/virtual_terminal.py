"""The simulator as the virtual arm: its valve terminal on a CAN bus instead of a topic.

With the simulator's `can_terminal` parameter set (a python-can `interface:channel`, e.g.
`remote:ws://127.0.0.1:54000/`), commands come from the CAN protocol (what the gateway's
CAN backend sends) rather than from `sim/pressure_command`, and the terminal's read-back
is the simulated pressure after the `sensors.pressure` noise and delay (its polling rate is
whoever polls it). bha_ros.can.virtual_arm holds the protocol side.

Channels the channel map wires but the simulator's model does not take (rotation and gripper
while the model takes the six bellows) are the terminal's own: the same valve lag as the
model's channels (the simulator's `valve_time_constant` and `valve_rate_limit`, stepped on the
simulation's time), and read back with the same noise and delay.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from bha_ros.errors import BhaError
from bha_ros.model.valves import ValveModel
from bha_ros.nodes.parameters import ParamSpec
from bha_ros.sensors.pressure_readback import PressureReadback, PressureReadbackSpec
from bha_ros.share import share_config

TERMINAL_PARAMS = (
    ParamSpec("can_terminal", "", "Be the valve terminal on this CAN bus, interface:channel (e.g. "
              "remote:ws://127.0.0.1:54000/); empty = take commands from sim/pressure_command", read_only=True),
    ParamSpec("can_config", "", "CAN settings YAML for the terminal's ids and channel map; empty = "
              "share/bha_ros/config/can.yaml", read_only=True),
)


class VirtualTerminal:
    """The simulator's side of the virtual arm.

    Args:
        node: the simulator (for its log).
        p: the simulator's parameter values (read again at every step: the valve parameters
            may change at run time).
        names: the channels the simulator's model takes, in its order.
    """

    def __init__(self, node: Node, p: dict, names: tuple[str, ...]) -> None:
        from bha_ros.can.emulator import DEFAULT_EMULATOR_REPLY_ID
        from bha_ros.can.settings import load_can_settings
        from bha_ros.can.virtual_arm import PhysicsTerminal

        interface, sep, channel = p["can_terminal"].partition(":")
        if not sep or not interface or not channel:
            raise BhaError(f"parameter can_terminal: {p['can_terminal']!r} is not interface:channel "
                           f"(e.g. remote:ws://127.0.0.1:54000/)")
        settings = load_can_settings(p["can_config"] or share_config("can.yaml"))
        reply_id = settings.reply_id if settings.reply_id is not None else DEFAULT_EMULATOR_REPLY_ID
        self.p = p
        self.names = names
        # The wired channels the model does not take: this terminal's own valves.
        self.own_names = tuple(n for n in settings.channel_map.names if n not in names)
        self.own_valves = ValveModel(len(self.own_names), p["valve_time_constant"], p["valve_rate_limit"])
        self._own_time_s: float | None = None
        self.terminal = PhysicsTerminal(channel, settings.channel_map, interface=interface,
                                        request_id=settings.request_id, reply_id=reply_id,
                                        status_layout=settings.status_layout)
        spec = PressureReadbackSpec(rate_hz=1e3, resolution_mbar=1e-3, noise_mbar=p["sensors.pressure.noise"],
                                    delay_s=p["sensors.pressure.delay"])
        # Noise and delay here; the terminal's own reply rounds to whole mbar. The own channels
        # have a read-back of their own, so that the model's channels draw the same noise.
        self.readback = PressureReadback(spec, seed=int(p["sensors.seed"]) + 2)
        self.own_readback = PressureReadback(spec, seed=int(p["sensors.seed"]) + 3)
        try:
            self.terminal.start()
        except Exception as exc:  # python-can raises many types for a bus it cannot open
            raise BhaError(f"parameter can_terminal: cannot open {p['can_terminal']}: {exc}") from None
        own = f"; {', '.join(self.own_names)} modelled by the terminal (valve lag only)" if self.own_names else ""
        node.get_logger().info(f"virtual arm: valve terminal on {p['can_terminal']} "
                               f"(request id 0x{settings.request_id:03X}, reply id 0x{reply_id:03X}){own}")

    def command_pa(self, current_pa: np.ndarray) -> np.ndarray:
        """What the model's channels are driven towards, Pa (the model's order)."""
        return self.terminal.command_pa(self.names, current_pa)

    def report(self, time_s: float, pressures_pa: np.ndarray) -> None:
        """The model's pressures at simulation time `time_s` (Pa); the own channels' valves
        step to the same time, and the terminal's read-back follows both."""
        self._step_own(time_s)
        reading = self.readback.offer(time_s, pressures_pa)
        if reading is not None:
            self.terminal.report_pa(self.names, reading)
        if self.own_names:
            own = self.own_readback.offer(time_s, self.own_valves.pressure_pa)
            if own is not None:
                self.terminal.report_pa(self.own_names, own)

    def own_pressures_pa(self) -> np.ndarray:
        """The true pressures of the own channels (`own_names` order), Pa."""
        return self.own_valves.pressure_pa.copy()

    def _step_own(self, time_s: float) -> None:
        if not self.own_names:
            return
        dt = 0.0 if self._own_time_s is None else time_s - self._own_time_s
        self._own_time_s = time_s
        if dt <= 0:
            return  # the first report anchors the time; a clock run backwards (reset) re-anchors
        self.own_valves.time_constant_s = self.p["valve_time_constant"]
        self.own_valves.rate_limit_pa_per_s = self.p["valve_rate_limit"]
        command = self.terminal.command_pa(self.own_names, self.own_valves.pressure_pa)
        self.own_valves.step(command, dt)

    def reset(self) -> None:
        self.readback.reset()
        self.own_readback.reset()
        self.own_valves.reset()
        self._own_time_s = None

    def close(self) -> None:
        self.terminal.stop()
