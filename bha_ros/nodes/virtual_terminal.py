"""The simulator as the virtual arm: its valve terminal on a CAN bus instead of a topic.

With the simulator's `can_terminal` parameter set (a python-can `interface:channel`, e.g.
`remote:ws://127.0.0.1:54000/`), commands come from the CAN protocol (what the gateway's
CAN backend sends) rather than from `sim/pressure_command`, and the terminal's read-back
is the simulated pressure after the `sensors.pressure` noise and delay (its polling rate is
whoever polls it). bha_ros.can.virtual_arm holds the protocol side.
"""
from __future__ import annotations

import numpy as np
from rclpy.node import Node

from bha_ros.errors import BhaError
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
    """The simulator's side of the virtual arm."""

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
        self.names = names
        self.terminal = PhysicsTerminal(channel, settings.channel_map, interface=interface,
                                        request_id=settings.request_id, reply_id=reply_id,
                                        status_layout=settings.status_layout)
        spec = PressureReadbackSpec(rate_hz=1e3, resolution_mbar=1e-3, noise_mbar=p["sensors.pressure.noise"],
                                    delay_s=p["sensors.pressure.delay"])
        # Noise and delay here; the terminal's own reply rounds to whole mbar.
        self.readback = PressureReadback(spec, seed=int(p["sensors.seed"]) + 2)
        try:
            self.terminal.start()
        except Exception as exc:  # python-can raises many types for a bus it cannot open
            raise BhaError(f"parameter can_terminal: cannot open {p['can_terminal']}: {exc}") from None
        node.get_logger().info(f"virtual arm: valve terminal on {p['can_terminal']} "
                               f"(request id 0x{settings.request_id:03X}, reply id 0x{reply_id:03X})")

    def command_pa(self, current_pa: np.ndarray) -> np.ndarray:
        return self.terminal.command_pa(self.names, current_pa)

    def report(self, time_s: float, pressures_pa: np.ndarray) -> None:
        reading = self.readback.offer(time_s, pressures_pa)
        if reading is not None:
            self.terminal.report_pa(self.names, reading)

    def reset(self) -> None:
        self.readback.reset()

    def close(self) -> None:
        self.terminal.stop()
