"""The valve terminal with the arm's physics behind it, for a CAN bus shared by processes.

`PhysicsTerminal` answers the terminal's protocol exactly as `ValveTerminalEmulator` does
(same request decoding, replies, status and error handling), but its pressures are not the
emulator's own first-order lag: a simulator feeds them in (`report_pa`, the valve model's
output after the read-back's noise and delay) and takes the accepted set-points out
(`command_pa`), channel by channel name (the model's bellows, and rotation and gripper
whichever side models them). The simulator node does this when its `can_terminal` parameter is set,
which makes it the "virtual arm" of `bha bringup --backend can --virtual-arm`.

`loopback_bus_url` and `start_bus_server` run python-can-remote's server on 127.0.0.1
only (never the server's default 0.0.0.0): every process opens
can.Bus(interface="remote", channel=<url>) and sees every other process's frames.
"""
from __future__ import annotations

import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from bha_ros.can.channel_map import ChannelMap
from bha_ros.can.emulator import ValveTerminalEmulator
from bha_ros.errors import BhaError

PA_PER_MBAR = 100.0
LOOPBACK = "127.0.0.1"


class PhysicsTerminal(ValveTerminalEmulator):
    """The emulator's protocol handling; pressures from outside (see the module docstring).

    Args:
        channel, interface: the bus (e.g. remote, ws://127.0.0.1:PORT/).
        channel_map: which terminal channel feeds which channel of the arm.
        **kwargs: the emulator's (request_id, reply_id, status_layout, tolerance_mbar).
    """

    def __init__(self, channel: str, channel_map: ChannelMap, *, interface: str = "remote", **kwargs) -> None:
        super().__init__(channel, interface=interface, time_constant_s=0.0, **kwargs)
        self.channel_map = channel_map

    def _advance(self) -> None:
        """The pressures are the simulator's (set by report_pa), not an internal lag."""

    def command_pa(self, names: tuple[str, ...], current_pa: np.ndarray) -> np.ndarray:
        """The pressures the terminal's loop drives each channel (`names` order) towards, Pa:
        the accepted set-points in closed loop; with the loop off the valves are closed and
        the pressures stay where they are."""
        with self._lock:
            closed, setpoints = self._closed_loop, list(self._setpoints)
        if not closed:
            return np.asarray(current_pa, float).copy()
        by_name = dict(zip(self.channel_map.names, self.channel_map.from_terminal_mbar(setpoints)))
        return np.array([max(0.0, by_name[n]) for n in names])

    def report_pa(self, names: tuple[str, ...], pressures_pa: np.ndarray) -> None:
        """Set the pressures the terminal measures on the channels of `names` (Pa, `names`
        order); the other channels keep theirs (those no name maps to read 0)."""
        channels = [self.channel_map.channel_of(name) - 1 for name in names]
        with self._lock:
            for channel, pa in zip(channels, np.asarray(pressures_pa, float)):
                self._pressures[channel] = pa / PA_PER_MBAR


def loopback_bus_url(port: int) -> str:
    return f"ws://{LOOPBACK}:{port}/"


def free_loopback_port() -> int:
    """A TCP port free on 127.0.0.1 right now (the OS picks it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((LOOPBACK, 0))
        return int(s.getsockname()[1])


def bus_server_command(port: int, channel: str) -> list[str]:
    """python-can-remote's server holding a `virtual` bus, bound to 127.0.0.1 only."""
    return [sys.executable, "-m", "can_remote", "-i", "virtual", "-c", channel, "-H", LOOPBACK, "-p", str(port)]


def wait_for_port(port: int, timeout_s: float, process: subprocess.Popen | None = None) -> None:
    """Until something accepts TCP connections on 127.0.0.1:port.

    Raises:
        BhaError: nothing listens within timeout_s (or `process` exited).
    """
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if process is not None and process.poll() is not None:
            raise BhaError(f"CAN bus server exited with status {process.returncode} before listening")
        try:
            with socket.create_connection((LOOPBACK, port), timeout=0.2):
                return
        except OSError:
            time.sleep(0.05)
    raise BhaError(f"CAN bus server not listening on {LOOPBACK}:{port} after {timeout_s:g} s")


def start_bus_server(port: int, channel: str = "bha_virtual_arm", log: Path | None = None) -> subprocess.Popen:
    """Start the loopback bus server and wait until it listens (the caller stops it)."""
    out = open(log, "w") if log is not None else subprocess.DEVNULL
    proc = subprocess.Popen(bus_server_command(port, channel), stdout=out, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        wait_for_port(port, 20.0, proc)
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    return proc


def wait_for_terminal(url: str, timeout_s: float, process: subprocess.Popen | None = None) -> None:
    """Until a valve terminal answers a status request on the loopback bus at `url` (the
    virtual arm is up: its model is built and it listens), as the real terminal is powered
    before the gateway starts.

    Raises:
        BhaError: no answer within timeout_s, or `process` (the simulator) exited.
    """
    from bha_ros.can.codec import ChannelCode, Command, encode_simple
    from bha_ros.can.transport import CanTransport, TransportError

    deadline = time.monotonic() + timeout_s
    with CanTransport("remote", url) as transport:
        while time.monotonic() < deadline:
            if process is not None and process.poll() is not None:
                raise BhaError(f"the virtual arm (simulator) exited with status {process.returncode} "
                               "before its terminal answered")
            try:
                transport.request(encode_simple(Command.STATUS, ChannelCode.ALL), timeout_s=0.2, retries=0)
                return
            except TransportError:
                continue
    raise BhaError(f"no valve terminal answered on {url} within {timeout_s:g} s")


@contextmanager
def running_bus_server(url: str, log_dir: Path | None = None) -> Iterator[str]:
    """The loopback bus server of `url` (from `loopback_bus_url`) while the block runs; its
    output goes to log_dir/can_bus_server.log (None: discarded)."""
    port = int(url.rstrip("/").rsplit(":", 1)[1])
    if log_dir is not None:
        log_dir.mkdir(parents=True, exist_ok=True)
    server = start_bus_server(port, log=None if log_dir is None else log_dir / "can_bus_server.log")
    try:
        yield url
    finally:
        server.terminate()
        try:
            server.wait(5.0)
        except subprocess.TimeoutExpired:
            server.kill()
            server.wait()

