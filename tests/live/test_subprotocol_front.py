"""flexjoint_live.subprotocol_front / live_server: `foxglove.websocket.v1` clients are served by the SDK
server (under its name `foxglove.sdk.v1`), SDK-name clients pass through, bad ports and hosts are named."""

from __future__ import annotations

import asyncio
import json
import socket

import foxglove
import pytest
import websockets

from flexjoint_core.exceptions import ConfigError
from flexjoint_live.live_server import start_live_server
from flexjoint_live.subprotocol_front import LEGACY_SUBPROTOCOL, rename_offer

REQUEST = (b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
           b"Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n")


def test_only_a_legacy_offer_is_renamed():
    head, renamed = rename_offer(REQUEST + b"sec-websocket-protocol: foxglove.websocket.v1, other\r\n\r\n")
    assert renamed
    assert b"sec-websocket-protocol: foxglove.sdk.v1, other\r\n" in head
    assert head.replace(b"foxglove.sdk.v1", b"foxglove.websocket.v1") == (
        REQUEST + b"sec-websocket-protocol: foxglove.websocket.v1, other\r\n\r\n")
    for offer in (b"Sec-WebSocket-Protocol: foxglove.sdk.v1, foxglove.websocket.v1\r\n",
                  b"Sec-WebSocket-Protocol: foxglove.sdk.v1.1\r\n", b""):
        head = REQUEST + offer + b"\r\n"
        assert rename_offer(head) == (head, False)


@pytest.fixture
def server():
    live = start_live_server("127.0.0.1", 0, name="front_test", backlog=64)
    channel = foxglove.Channel("/front_test", schema={"type": "object"})
    yield live, channel
    channel.close()
    live.stop()


@pytest.mark.parametrize("offer, chosen", [
    ((LEGACY_SUBPROTOCOL,), LEGACY_SUBPROTOCOL),
    (("foxglove.sdk.v1",), "foxglove.sdk.v1"),
    (("foxglove.sdk.v1", LEGACY_SUBPROTOCOL), "foxglove.sdk.v1"),
])
def test_both_names_reach_the_sdk_server(server, offer, chosen):
    live, channel = server

    async def client():
        async with websockets.connect(live.url, subprotocols=list(offer)) as ws:
            assert ws.subprotocol == chosen
            assert json.loads(await ws.recv())["op"] == "serverInfo"
            advertise = json.loads(await ws.recv())
            (ch,) = [c for c in advertise["channels"] if c["topic"] == "/front_test"]
            subscribe = {"op": "subscribe", "subscriptions": [{"id": 7, "channelId": ch["id"]}]}
            await ws.send(json.dumps(subscribe))
            payload = {"k": 42}
            while True:  # the subscription takes effect when the server has read it: log until one arrives
                channel.log(payload)
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.2)
                except TimeoutError:
                    continue
                assert frame[0] == 1 and int.from_bytes(frame[1:5], "little") == 7
                return json.loads(frame[13:])

    assert asyncio.run(asyncio.wait_for(client(), 30)) == {"k": 42}


def test_port_in_use_and_unknown_host_are_named():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(ConfigError, match=rf"^port: got {port}; accepted: a free TCP port .*in use"):
            start_live_server("127.0.0.1", port, name="front_test", backlog=64)
    with pytest.raises(ConfigError, match=r"^host: got 'no-such-host.invalid'"):
        start_live_server("no-such-host.invalid", 0, name="front_test", backlog=64)
