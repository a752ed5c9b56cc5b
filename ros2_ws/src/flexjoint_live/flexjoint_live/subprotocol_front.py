"""A TCP front for the SDK's WebSocket server that also accepts the subprotocol name `foxglove.websocket.v1`.

The Foxglove WebSocket protocol v1 is negotiated by foxglove-sdk under the name `foxglove.sdk.v1` (and
`foxglove.sdk.v1.1`); the protocol is the same as the one older clients ask for as `foxglove.websocket.v1`
(Foxglove Studio, Lichtblick before its 2025 releases, most hand-written clients), which the SDK refuses with
HTTP 400. The front listens on the public host:port, reads each connection's HTTP upgrade request, and when
the client offers `foxglove.websocket.v1` but none of the SDK's names it offers `foxglove.sdk.v1` instead and
names the server's answer back `foxglove.websocket.v1` (Sec-WebSocket-Accept depends on the key only). Then
it copies the bytes both ways unchanged (whole TCP reads, no per-frame work) between the client and the SDK
server on a loopback port. Clients that offer an SDK name are passed through as they are.

The listening socket is bound in the constructor, so a port in use or an unknown host raises OSError there;
the connections are served by an asyncio loop in a daemon thread until `close()`.
"""

from __future__ import annotations

import asyncio
import contextlib
import re
import socket
import threading

__all__ = ["LEGACY_SUBPROTOCOL", "SDK_SUBPROTOCOLS", "SubprotocolFront", "rename_offer"]

LEGACY_SUBPROTOCOL = "foxglove.websocket.v1"
SDK_SUBPROTOCOLS = ("foxglove.sdk.v1", "foxglove.sdk.v1.1")
MAX_HEAD_BYTES = 64 * 1024
CHUNK_BYTES = 256 * 1024
_PROTOCOL_LINE = re.compile(rb"^(sec-websocket-protocol[ \t]*:[ \t]*)(.*)$", re.IGNORECASE)


def rename_offer(head: bytes) -> tuple[bytes, bool]:
    """An HTTP request head with `foxglove.websocket.v1` offered as `foxglove.sdk.v1` when the client offers
    no SDK name; (head, True when renamed)."""
    lines = head.split(b"\r\n")
    offered = [token.strip().decode("latin-1") for line in lines if (m := _PROTOCOL_LINE.match(line))
               for token in m.group(2).split(b",")]
    if LEGACY_SUBPROTOCOL not in offered or any(name in offered for name in SDK_SUBPROTOCOLS):
        return head, False
    out = []
    for line in lines:
        match = _PROTOCOL_LINE.match(line)
        if match:
            tokens = [t.strip() for t in match.group(2).split(b",")]
            tokens = [SDK_SUBPROTOCOLS[0].encode() if t == LEGACY_SUBPROTOCOL.encode() else t for t in tokens]
            line = match.group(1) + b", ".join(tokens)
        out.append(line)
    return b"\r\n".join(out), True


def _rename_answer(head: bytes) -> bytes:
    """The server's response head with its chosen `foxglove.sdk.v1` named `foxglove.websocket.v1`."""
    out = []
    for line in head.split(b"\r\n"):
        match = _PROTOCOL_LINE.match(line)
        if match and match.group(2).strip() == SDK_SUBPROTOCOLS[0].encode():
            line = match.group(1) + LEGACY_SUBPROTOCOL.encode()
        out.append(line)
    return b"\r\n".join(out)


async def _read_head(reader: asyncio.StreamReader) -> bytes:
    """Bytes up to and including the blank line that ends an HTTP head (b"" if the peer closed first)."""
    try:
        return await reader.readuntil(b"\r\n\r\n")
    except asyncio.IncompleteReadError as exc:
        return exc.partial
    except asyncio.LimitOverrunError:
        return b""


async def _pump(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
    try:
        while chunk := await reader.read(CHUNK_BYTES):
            writer.write(chunk)
            await writer.drain()
    except (ConnectionError, OSError):
        pass
    finally:
        with contextlib.suppress(ConnectionError, OSError, RuntimeError):
            writer.close()


class SubprotocolFront:
    """Serves host:port in front of the SDK server at 127.0.0.1:backend_port (see the module docstring)."""

    def __init__(self, host: str, port: int, backend_port: int) -> None:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)  # socket.gaierror: unknown host
        family, _type, _proto, _name, address = infos[0]
        self._socket = socket.socket(family, socket.SOCK_STREAM)
        try:
            self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._socket.bind(address)
            self._socket.listen(64)
        except OSError:
            self._socket.close()
            raise
        self.port = int(self._socket.getsockname()[1])
        self._backend_port = backend_port
        self._loop = asyncio.new_event_loop()
        self._started = threading.Event()
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._run, name="flexjoint_live_front", daemon=True)
        self._thread.start()
        self._started.wait(5.0)

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._serve())
        self._loop.close()

    async def _serve(self) -> None:
        self._stop = asyncio.Event()
        server = await asyncio.start_server(self._connection, sock=self._socket, limit=MAX_HEAD_BYTES)
        self._started.set()
        async with server:
            await self._stop.wait()
            server.close()
            tasks = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
            for task in tasks:
                task.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)

    async def _connection(self, client_r: asyncio.StreamReader, client_w: asyncio.StreamWriter) -> None:
        backend_w = None
        try:
            head = await _read_head(client_r)
            if not head:
                return
            head, renamed = rename_offer(head)
            backend_r, backend_w = await asyncio.open_connection("127.0.0.1", self._backend_port,
                                                                 limit=MAX_HEAD_BYTES)
            backend_w.write(head)
            await backend_w.drain()
            answer = await _read_head(backend_r)
            client_w.write(_rename_answer(answer) if renamed else answer)
            await client_w.drain()
            await asyncio.gather(_pump(client_r, backend_w), _pump(backend_r, client_w))
        except (ConnectionError, OSError):
            pass
        finally:
            for writer in (client_w, backend_w):
                if writer is not None:
                    with contextlib.suppress(ConnectionError, OSError, RuntimeError):
                        writer.close()

    def close(self) -> None:
        """Stop listening and drop the connections (idempotent)."""
        if self._thread.is_alive() and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
            self._thread.join(5.0)
        with contextlib.suppress(OSError):
            self._socket.close()
