"""The viewer's Foxglove WebSocket server (Foxglove SDK): one channel per viewer topic.

Messages go out as the CDR bytes they arrived as; the log time is the receive time, ns
since the epoch. A latched topic's last message is sent again whenever a client subscribes
to it (a WebSocket client that connects after robot_description was published still gets
the model), as a transient-local subscriber would receive it. No rclpy.
"""
from __future__ import annotations

import threading
from collections.abc import Sequence

import foxglove
from foxglove.websocket import ChannelView, Client, ServerListener, WebSocketServer

from bha_ros.errors import BhaError
from bha_ros.viewer.topics import ChannelSpec

# Only connections from this machine unless the user opens it (the server takes no login).
DEFAULT_HOST = "127.0.0.1"
# The Foxglove app's default for a "Foxglove WebSocket" connection.
DEFAULT_PORT = 8765


class _LatchedResend(ServerListener):
    """ServerListener: on a subscription to a latched channel, send its last message again."""

    def __init__(self, bridge: FoxgloveBridge) -> None:
        self.bridge = bridge

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self.bridge.resend_latched(channel.topic)


class FoxgloveBridge:
    """A running Foxglove WebSocket server with a channel for each of `specs`."""

    def __init__(self, specs: Sequence[ChannelSpec], host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 name: str = "bha_ros viewer") -> None:
        if not 0 <= port <= 65535:
            raise BhaError(f"viewer port {port}: allowed 0..65535 (0 = any free port)")
        self.context = foxglove.Context()  # our own: the SDK's global one may hold others' channels
        self.channels = {
            s.topic: foxglove.Channel(s.topic, message_encoding=s.message_encoding, context=self.context,
                                      schema=foxglove.Schema(name=s.schema_name, encoding=s.schema_encoding,
                                                             data=s.schema_text.encode()))
            for s in specs}
        self.latched = {s.topic for s in specs if s.latched}
        self._last: dict[str, tuple[bytes, int]] = {}
        self._lock = threading.Lock()
        try:
            self.server: WebSocketServer = foxglove.start_server(
                name=name, host=host, port=port, context=self.context, server_listener=_LatchedResend(self))
        except RuntimeError as exc:  # the SDK's error for a port in use or a bad address
            raise BhaError(f"viewer: cannot serve on {host}:{port}: {exc}") from None

    @property
    def port(self) -> int:
        """The port it listens on (the one chosen when asked for 0)."""
        return self.server.port

    def forward(self, topic: str, cdr: bytes, log_time_ns: int) -> None:
        """Send one message (its CDR bytes) to every client subscribed to `topic`."""
        if topic in self.latched:
            with self._lock:
                self._last[topic] = (cdr, log_time_ns)
        self.channels[topic].log(cdr, log_time=log_time_ns)

    def resend_latched(self, topic: str) -> None:
        with self._lock:
            last = self._last.get(topic)
        if last is not None:
            self.channels[topic].log(last[0], log_time=last[1])

    def stop(self) -> None:
        self.server.stop()
