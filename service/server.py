"""The HTTP protocol ``bearing-cm serve`` runs: uvicorn's httptools one, with read timeouts.

uvicorn bounds the idle time between two requests of a connection (``timeout_keep_alive``)
but not the time a client takes to send a request: a client that stalls in the middle of
its head or body holds its connection, and its request, for ever (slowloris). Here a
request head must be complete within ``BCM_HEADER_TIMEOUT_S`` of its first byte (or of
the connection), else the answer is 408 and the connection closes; a body that sends
nothing for ``BCM_BODY_TIMEOUT_S`` (plus a grace, so that the upload route's own 408
goes out first) closes the connection. A stall while the server itself has paused
reading (flow control) is never the client's.
"""

from __future__ import annotations

import asyncio
from typing import Any

from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol

from service.config import get_settings

# The protocol's body timeout is the route's plus this, s: the route answers 408 first.
_BODY_GRACE_S = 5.0
_TIMEOUT_RESPONSE = (
    b"HTTP/1.1 408 Request Timeout\r\n"
    b"content-type: text/plain; charset=utf-8\r\n"
    b"content-length: 33\r\n"
    b"connection: close\r\n\r\n"
    b"the request head took too long.\r\n"
)


class TimedHttpToolsProtocol(HttpToolsProtocol):
    """``HttpToolsProtocol`` that times out slow request heads and stalled bodies."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        settings = get_settings()
        self._head_timeout_s = settings.header_timeout_s
        self._body_timeout_s = settings.body_timeout_s + _BODY_GRACE_S
        self._read_timer: asyncio.TimerHandle | None = None

    def _arm(self, delay_s: float, handler: Any) -> None:
        self._disarm()
        self._read_timer = self.loop.call_later(delay_s, handler)

    def _disarm(self) -> None:
        if self._read_timer is not None:
            self._read_timer.cancel()
            self._read_timer = None

    def _between_requests(self) -> bool:
        return self.cycle is None or self.cycle.response_complete

    def connection_made(self, transport: asyncio.Transport) -> None:  # type: ignore[override]
        super().connection_made(transport)
        self._arm(self._head_timeout_s, self._head_timed_out)

    def connection_lost(self, exc: Exception | None) -> None:
        self._disarm()
        super().connection_lost(exc)

    def data_received(self, data: bytes) -> None:
        if self._read_timer is None and self._between_requests():
            self._arm(self._head_timeout_s, self._head_timed_out)
        super().data_received(data)

    def on_headers_complete(self) -> None:
        self._arm(self._body_timeout_s, self._body_timed_out)
        super().on_headers_complete()

    def on_body(self, body: bytes) -> None:
        self._arm(self._body_timeout_s, self._body_timed_out)
        super().on_body(body)

    def on_message_complete(self) -> None:
        self._disarm()
        super().on_message_complete()

    def _head_timed_out(self) -> None:
        self._read_timer = None
        if not self.transport.is_closing() and self._between_requests():
            self.transport.write(_TIMEOUT_RESPONSE)
            self.transport.close()

    def _body_timed_out(self) -> None:
        self._read_timer = None
        if self.transport.is_closing():
            return
        if self.flow.read_paused:  # the server is not reading: not the client's stall
            self._arm(self._body_timeout_s, self._body_timed_out)
            return
        self.transport.close()
