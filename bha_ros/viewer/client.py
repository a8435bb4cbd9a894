"""A minimal client of the Foxglove WebSocket protocol (foxglove.websocket.v1), written from
its specification: connect, read the advertised channels, subscribe, receive message data.

For the tests and bench/view_latency.py (and a quick look from a terminal): it decodes
each payload with the channel's advertised ros2msg schema alone (mcap_ros2's dynamic
decoder, what a bag reader does), so a message that decodes proves the schema is right.
No rclpy.
"""
from __future__ import annotations

import json
import struct
import time
from collections.abc import Iterable
from contextlib import ExitStack
from dataclasses import dataclass
from typing import Any

from mcap_ros2._dynamic import generate_dynamic
from websockets.exceptions import ConnectionClosed, InvalidHandshake
from websockets.sync.client import ClientConnection, connect

from bha_ros.errors import BhaError

# The protocol's names: the SDK's servers speak foxglove.sdk.v1 (the same frames as the
# published foxglove.websocket.v1 for what is used here), older servers the latter.
SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
# Binary server opcodes of the specification.
_MESSAGE_DATA = 0x01
_MESSAGE_HEADER = struct.Struct("<BIQ")  # opcode, subscription id, log time ns


@dataclass(frozen=True)
class Advertised:
    """A channel as the server advertised it."""

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str
    schema: str


@dataclass(frozen=True)
class Received:
    """One message data frame: topic, log time (ns, the server's), raw payload, arrival
    (time.time_ns() when read here)."""

    topic: str
    log_time_ns: int
    payload: bytes
    received_ns: int


class FoxgloveClient:
    """One connection to a Foxglove WebSocket server."""

    def __init__(self, url: str, open_timeout_s: float = 5.0) -> None:
        self._stack = ExitStack()  # websockets wants its connection entered as a context
        try:
            self.ws: ClientConnection = self._stack.enter_context(connect(
                url, subprotocols=list(SUBPROTOCOLS), open_timeout=open_timeout_s,  # type: ignore[arg-type]
                max_size=None))
        except (OSError, TimeoutError, InvalidHandshake) as exc:
            raise BhaError(f"cannot connect to {url}: {exc}") from None
        self.channels: dict[int, Advertised] = {}
        self.server_info: dict[str, Any] = {}
        self._subscribed: dict[int, int] = {}  # subscription id -> channel id
        self._decoders: dict[str, Any] = {}
        self._pending: list[Received] = []

    def close(self) -> None:
        self._stack.close()

    def __enter__(self) -> FoxgloveClient:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def wait_for_channels(self, topics: Iterable[str], timeout_s: float = 5.0) -> dict[str, Advertised]:
        """The advertised channels of `topics`, once all are advertised.

        Raises:
            BhaError: not all were advertised within `timeout_s`.
        """
        wanted = set(topics)
        deadline = time.monotonic() + timeout_s
        while not wanted <= {c.topic for c in self.channels.values()}:
            if not self._read_one(deadline):
                missing = wanted - {c.topic for c in self.channels.values()}
                raise BhaError(f"not advertised within {timeout_s} s: {', '.join(sorted(missing))}")
        return {c.topic: c for c in self.channels.values() if c.topic in wanted}

    def subscribe(self, channels: Iterable[Advertised]) -> None:
        subs = []
        for channel in channels:
            sub_id = len(self._subscribed) + 1
            self._subscribed[sub_id] = channel.id
            subs.append({"id": sub_id, "channelId": channel.id})
        self.ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))

    def receive(self, timeout_s: float) -> Received | None:
        """The next message data frame, or None after `timeout_s` without one."""
        deadline = time.monotonic() + timeout_s
        while not self._pending:
            if not self._read_one(deadline):
                return None
        return self._pending.pop(0)

    def decode(self, message: Received) -> Any:
        """The message decoded with its channel's advertised schema (fields as attributes)."""
        channel = next(c for c in self.channels.values() if c.topic == message.topic)
        if channel.schema_encoding != "ros2msg" or channel.encoding != "cdr":
            raise BhaError(f"{channel.topic}: {channel.encoding}/{channel.schema_encoding}, not cdr/ros2msg")
        if channel.schema_name not in self._decoders:
            self._decoders[channel.schema_name] = generate_dynamic(channel.schema_name, channel.schema)[
                channel.schema_name]
        return self._decoders[channel.schema_name](message.payload)

    def _read_one(self, deadline: float) -> bool:
        """Read one frame (before `deadline`, monotonic s) and file it; False on timeout."""
        try:
            frame = self.ws.recv(timeout=max(0.0, deadline - time.monotonic()))
        except TimeoutError:
            return False
        except ConnectionClosed as exc:
            raise BhaError(f"the server closed the connection: {exc}") from None
        now_ns = time.time_ns()
        if isinstance(frame, str):
            self._on_text(json.loads(frame))
        elif frame and frame[0] == _MESSAGE_DATA:
            _, sub_id, log_time = _MESSAGE_HEADER.unpack_from(frame)
            channel = self.channels[self._subscribed[sub_id]]
            self._pending.append(Received(channel.topic, log_time, bytes(frame[_MESSAGE_HEADER.size:]), now_ns))
        return True

    def _on_text(self, msg: dict[str, Any]) -> None:
        op = msg.get("op")
        if op == "serverInfo":
            self.server_info = msg
        elif op == "advertise":
            for c in msg["channels"]:
                self.channels[c["id"]] = Advertised(c["id"], c["topic"], c["encoding"], c["schemaName"],
                                                    c.get("schemaEncoding", ""), c["schema"])
        elif op == "unadvertise":
            for channel_id in msg["channelIds"]:
                self.channels.pop(channel_id, None)
