"""``TransactionRoute``: a route whose database transaction ends in the thread that ran it.

Sync routes and their dependencies run on AnyIO's 40-thread pool, one call each: the
API-key lookup, the route, the response's validation and the session's teardown each
wait for a thread. A session holds its pooled connection from its first query to the
end of its transaction, so a transaction left open across those waits holds a
connection while its request only queues for a thread. The connections held were then
bounded by the requests in flight, not by the threads, and a bounded pool deadlocked
once more requests were in flight than it had connections (threads waiting for
connections held by requests waiting for threads), ending in QueuePool timeouts.

So the key lookup ends its read transaction before it returns (``service.auth.deps``),
and this route class commits the request's session in the route's own thread as soon
as the route returns. What a route returns is built from objects already loaded
(``expire_on_commit`` is off), so nothing reopens a transaction before the teardown,
which then finds nothing left to do. A route that raises leaves its transaction to the
teardown, which rolls it back. Every connection is then held only while a thread works
with it, at most one per request thread.
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable
from typing import Any

from fastapi.routing import APIRoute
from sqlalchemy.orm import Session

__all__ = ["TransactionRoute", "ends_transactions"]


def ends_transactions(endpoint: Callable[..., Any]) -> Callable[..., Any]:
    """``endpoint`` that commits every ``Session`` it was given once it has returned."""
    if inspect.iscoroutinefunction(endpoint):
        # Coroutine routes do their database work in threads of their own choosing.
        return endpoint

    @functools.wraps(endpoint)
    def run(*args: Any, **kwargs: Any) -> Any:
        result = endpoint(*args, **kwargs)
        for value in (*args, *kwargs.values()):
            if isinstance(value, Session):
                value.commit()
        return result

    return run


class TransactionRoute(APIRoute):
    """An ``APIRoute`` whose sync endpoint commits its session in its own thread."""

    def __init__(self, path: str, endpoint: Callable[..., Any], **kwargs: Any) -> None:
        super().__init__(path, ends_transactions(endpoint), **kwargs)
