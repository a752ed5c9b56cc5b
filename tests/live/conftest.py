"""Fixture `ws_collect`: a Foxglove WebSocket protocol (foxglove.websocket.v1) client of our own, on the
`websockets` package (not the SDK that serves it).

The protocol is the Foxglove WebSocket protocol v1 (foxglove/ws-protocol docs/spec.md). foxglove-sdk 0.30.3
negotiates it under the subprotocol name `foxglove.sdk.v1` (or `foxglove.sdk.v1.1`), the live node's front
also under the older name `foxglove.websocket.v1`; by default the client offers both, as current Foxglove
and Lichtblick releases do.

Text frames are JSON with an `op` (serverInfo, advertise, ...); a binary Message Data frame is opcode 0x01,
uint32 subscription id, uint64 receive timestamp [ns] (little endian), then the payload as the channel's
`encoding` says (here `cdr` or `protobuf`).
"""

from __future__ import annotations

import asyncio
import base64
import json
import struct
from dataclasses import dataclass, field

import pytest
import websockets

SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.websocket.v1")
MESSAGE_DATA = 0x01
_HEADER = struct.Struct("<BIQ")


@dataclass
class Channel:
    id: int
    topic: str
    encoding: str
    schema_name: str
    schema: bytes  # text of a ros2msg schema, or the decoded bytes of a base64 (protobuf) one
    schema_encoding: str


@dataclass
class Received:
    subprotocol: str = ""
    server_info: dict = field(default_factory=dict)
    channels: dict[str, Channel] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)  # topic -> (time ns, payload)


def _channel(c: dict) -> Channel:
    encoding = c.get("schemaEncoding") or c["encoding"]
    raw = c["schema"]
    schema = base64.b64decode(raw) if encoding in ("protobuf", "flatbuffer") else raw.encode("utf-8")
    return Channel(c["id"], c["topic"], c["encoding"], c["schemaName"], schema, encoding)


async def collect(url: str, topics: list[str], *, subprotocols: tuple[str, ...] = SUBPROTOCOLS,
                  advertise_timeout_s: float = 30.0) -> Received:
    """Connect, wait until every topic is advertised, subscribe to them all in one request, and collect the
    messages until the server closes the connection."""
    out = Received()
    async with websockets.connect(url, subprotocols=list(subprotocols), max_size=None) as ws:
        out.subprotocol = ws.subprotocol
        if ws.subprotocol not in subprotocols:
            raise AssertionError(f"server chose subprotocol {ws.subprotocol!r}")
        async with asyncio.timeout(advertise_timeout_s):
            while not all(t in out.channels for t in topics):
                frame = await ws.recv()
                if isinstance(frame, str):
                    _on_text(json.loads(frame), out)
        subscriptions = [{"id": i, "channelId": out.channels[t].id} for i, t in enumerate(topics)]
        by_sub = {i: t for i, t in enumerate(topics)}
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
        try:
            async for frame in ws:
                if isinstance(frame, str):
                    _on_text(json.loads(frame), out)
                elif frame[0] == MESSAGE_DATA:
                    _op, sub, t_ns = _HEADER.unpack_from(frame)
                    out.messages.setdefault(by_sub[sub], []).append((t_ns, bytes(frame[_HEADER.size:])))
        except websockets.ConnectionClosedError:
            pass  # the server went away without a close frame: what was received stays
    return out


def _on_text(msg: dict, out: Received) -> None:
    if msg["op"] == "serverInfo":
        out.server_info = msg
    elif msg["op"] == "advertise":
        for c in msg["channels"]:
            out.channels[c["topic"]] = _channel(c)


@pytest.fixture(scope="session")
def ws_collect():
    """``ws_collect(url, [(topics, subprotocols), ...]) -> [Received, ...]``: one client per entry, all at
    once; each connects, subscribes and collects until the server closes."""
    async def clients(url, specs):
        return await asyncio.gather(*(collect(url, topics, subprotocols=protos) for topics, protos in specs))

    return lambda url, specs: asyncio.run(clients(url, specs))
