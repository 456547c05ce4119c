"""A minimal client of the Foxglove WebSocket protocol (``foxglove.websocket.v1``).

The protocol has a second name, ``foxglove.sdk.v1``: the same messages, and the only one
foxglove-sdk's server (0.30) accepts. The client offers both and takes the server's choice.

What the tests and ``benchmarks/bench_live_view.py`` use to watch ``live_view`` as
Foxglove would: connect, read the advertised channels, subscribe, receive message data.
Only what that needs is here (RFC 6455 framing over a plain socket, text and binary
frames, ping and close); it is no substitute for a browser's client.
"""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
import time
from dataclasses import dataclass
from typing import Any

__all__ = ["SUBPROTOCOLS", "FoxgloveClient", "MessageData"]

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
_TEXT, _BINARY, _CLOSE, _PING, _PONG = 0x1, 0x2, 0x8, 0x9, 0xA
_MESSAGE_DATA = 0x01   # first byte of a binary frame from the server
_MESSAGE_HEADER = struct.Struct("<BIQ")   # opcode, subscription id, log time (ns)


@dataclass(frozen=True)
class MessageData:
    """One message the server sent on a subscription.

    Attributes
    ----------
    subscription : int
        Subscription id (the client's, see :meth:`FoxgloveClient.subscribe`).
    log_time_ns : int
        Log time the server gave the message.
    payload : bytes
        The message, in the channel's encoding.
    """

    subscription: int
    log_time_ns: int
    payload: bytes


class FoxgloveClient:
    """Blocking client connected to one server.

    Parameters
    ----------
    host, port
        The server's address.
    timeout
        Seconds any read may block.

    Raises
    ------
    ConnectionError
        The server refused the upgrade or the subprotocol.
    """

    def __init__(self, host: str, port: int, timeout: float = 10.0) -> None:
        self._sock = socket.create_connection((host, port), timeout=timeout)
        self._buffer = bytearray()
        self._offset = 0   # of the first byte not yet read
        key = base64.b64encode(os.urandom(16)).decode()
        self._sock.sendall((f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\n"
                            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                            f"Sec-WebSocket-Version: 13\r\n"
                            f"Sec-WebSocket-Protocol: {', '.join(SUBPROTOCOLS)}\r\n\r\n").encode())
        head = self._read_until(b"\r\n\r\n").decode("latin-1").lower().split("\r\n")
        fields = dict(line.split(": ", 1) for line in head[1:] if ": " in line)
        self.subprotocol = fields.get("sec-websocket-protocol")
        """The protocol name the server chose."""
        if " 101 " not in head[0] or self.subprotocol not in SUBPROTOCOLS:
            raise ConnectionError(f"not a Foxglove WebSocket server: {head[0]!r}")
        self.channels: dict[int, dict[str, Any]] = {}
        """Advertised channels by id (``topic``, ``encoding``, ``schemaName``, ``schema``, …)."""
        self.server_info: dict[str, Any] = {}

    @classmethod
    def when_up(cls, host: str, port: int, wait_s: float = 60.0) -> FoxgloveClient:
        """Connect as soon as a server listens (it may still be starting), for ``wait_s`` at most.

        Raises
        ------
        ConnectionRefusedError
            Nothing listened within ``wait_s``.
        """
        deadline = time.monotonic() + wait_s
        while True:
            try:
                return cls(host, port)
            except ConnectionRefusedError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)

    def subscribe_all(self, channels: int) -> dict[str, int]:
        """Wait until ``channels`` channels are advertised, then subscribe to each.

        Returns
        -------
        dict of str to int
            Subscription id of each topic (as :class:`MessageData` names it).
        """
        while len(self.channels) < channels:
            self.receive()
        ids = {channel["topic"]: number for number, channel in enumerate(self.channels.values())}
        self.subscribe(dict(enumerate(self.channels)))
        return ids

    def receive(self) -> dict[str, Any] | MessageData | None:
        """The next message: a JSON operation (``advertise`` is also applied to :attr:`channels`),
        a :class:`MessageData`, or None for another binary message (time, …).

        Raises
        ------
        ConnectionError
            The server closed the connection.
        TimeoutError
            Nothing arrived within the timeout.
        """
        opcode, data = self._read_frame()
        if opcode == _TEXT:
            operation = json.loads(data)
            if operation.get("op") == "advertise":
                self.channels.update({c["id"]: c for c in operation["channels"]})
            elif operation.get("op") == "unadvertise":
                for channel_id in operation["channelIds"]:
                    self.channels.pop(channel_id, None)
            elif operation.get("op") == "serverInfo":
                self.server_info = operation
            return operation
        if data[0] == _MESSAGE_DATA:
            _, subscription, log_time = _MESSAGE_HEADER.unpack_from(data)
            return MessageData(subscription, log_time, data[_MESSAGE_HEADER.size:])
        return None

    def subscribe(self, subscriptions: dict[int, int]) -> None:
        """Subscribe to channels.

        Parameters
        ----------
        subscriptions : dict of int to int
            Channel id for each subscription id (chosen by the client).
        """
        self._send(_TEXT, json.dumps({"op": "subscribe", "subscriptions": [
            {"id": sub, "channelId": channel} for sub, channel in subscriptions.items()]}).encode())

    def close(self) -> None:
        """Send a close frame and close the socket."""
        try:
            self._send(_CLOSE, struct.pack(">H", 1000))
        except OSError:
            pass
        self._sock.close()

    def _send(self, opcode: int, payload: bytes) -> None:
        mask = os.urandom(4)
        size = len(payload)
        length = (struct.pack("B", 0x80 | size) if size < 126 else
                  struct.pack(">BH", 0x80 | 126, size) if size < 1 << 16 else
                  struct.pack(">BQ", 0x80 | 127, size))
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self._sock.sendall(bytes([0x80 | opcode]) + length + mask + masked)

    def _read_frame(self) -> tuple[int, bytes]:
        """One whole message (fragments joined), answering pings on the way."""
        opcode, message = None, b""
        while True:
            first, second = self._read(2)
            size = second & 0x7F
            if size == 126:
                size = struct.unpack(">H", self._read(2))[0]
            elif size == 127:
                size = struct.unpack(">Q", self._read(8))[0]
            payload = self._read(size)   # a server never masks
            kind = first & 0x0F
            if kind == _PING:
                self._send(_PONG, payload)
                continue
            if kind == _CLOSE:
                raise ConnectionError("the server closed the connection")
            if kind != _PONG:
                opcode = opcode or kind
                message += payload
                if first & 0x80:   # FIN
                    return opcode, message

    def _read(self, size: int) -> bytes:
        while len(self._buffer) - self._offset < size:
            self._fill()
        start = self._offset
        self._offset += size
        return bytes(self._buffer[start:self._offset])

    def _read_until(self, marker: bytes) -> bytes:
        while (end := self._buffer.find(marker, self._offset)) < 0:
            self._fill()
        return self._read(end - self._offset + len(marker))[:-len(marker)]

    def _fill(self) -> None:
        """Append what the socket has; what was read goes first (copied once, not per frame)."""
        chunk = self._sock.recv(65536)
        if not chunk:
            raise ConnectionError("the server closed the connection")
        del self._buffer[:self._offset]
        self._offset = 0
        self._buffer += chunk
