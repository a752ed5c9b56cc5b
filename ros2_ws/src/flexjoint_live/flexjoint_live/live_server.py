"""The live view's server: foxglove-sdk's WebSocket server on a loopback port behind the subprotocol front on
the public host:port (flexjoint_live.subprotocol_front), so that clients asking for the Foxglove WebSocket
protocol v1 as `foxglove.websocket.v1` or as the SDK's `foxglove.sdk.v1` are both served."""

from __future__ import annotations

import errno
import socket
from dataclasses import dataclass
from typing import Any

import foxglove
from foxglove.websocket import WebSocketServer

from flexjoint_core.exceptions import ConfigError
from flexjoint_live.subprotocol_front import SubprotocolFront

__all__ = ["LiveServer", "start_live_server"]


@dataclass
class LiveServer:
    sdk: WebSocketServer  # on 127.0.0.1:<backend port>
    front: SubprotocolFront  # on host:port
    url: str  # ws://host:port

    @property
    def port(self) -> int:
        return self.front.port

    def stop(self) -> None:
        """Stop the SDK server (its clients get a close frame through the front), then the front."""
        self.sdk.stop()
        self.front.close()


def start_live_server(host: str, port: int, *, name: str, backlog: int, listener: Any = None) -> LiveServer:
    """Serve on host:port (0: any free port), or raise ConfigError naming `port` (in use, not allowed) or
    `host` (unknown, not an address of this machine)."""
    try:
        sdk = foxglove.start_server(name=name, host="127.0.0.1", port=0, server_listener=listener,
                                    message_backlog_size=backlog)
    except RuntimeError as exc:  # the loopback port 0 cannot fail but for a broken network stack
        raise ConfigError("port", port, f"a port the SDK server can bind ({exc})") from None
    try:
        front = SubprotocolFront(host, port, sdk.port)
    except socket.gaierror as exc:
        sdk.stop()
        raise ConfigError("host", host, f"an address of this machine ({exc.strerror})") from None
    except (OSError, OverflowError) as exc:
        sdk.stop()
        reason = getattr(exc, "strerror", None) or str(exc)
        if getattr(exc, "errno", None) == errno.EADDRNOTAVAIL:
            raise ConfigError("host", host, f"an address of this machine ({reason})") from None
        raise ConfigError("port", port, f"a free TCP port on {host} (0: any free port) ({reason})") from None
    return LiveServer(sdk, front, f"ws://{host}:{front.port}")
