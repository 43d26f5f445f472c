"""Console sessions: sign in with an API key, a cookie thereafter, CSRF checks on changes.

The key is sent once, in the body of the sign-in form, and never stored or shown: the
browser gets a random session token in an ``HttpOnly``, ``SameSite=Strict`` cookie
scoped to ``/ui`` (``Secure`` over HTTPS), the database keeps its SHA-256. A session
carries the key's organization and role, so a read key's session sees everything of its
organization and can change nothing. Every change (POST) must come from this origin
(``Origin``/``Sec-Fetch-Site``) and carry the session's CSRF token (the synchronizer
token pattern, OWASP CSRF Prevention Cheat Sheet), in ``X-CSRF-Token`` or a form field.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from typing import Annotated
from urllib.parse import urlsplit

from fastapi import Depends, Request, Response
from sqlalchemy.orm import Session

from service.auth.service import Principal, Role, authenticate
from service.deps import SessionDep
from service.errors import Forbidden, Unauthorized
from service.orm.ui_sessions import UiSession
from service.ui import repository

COOKIE = "bcm_console"
CSRF_HEADER = "X-CSRF-Token"
SESSION_TTL = timedelta(hours=12)


@dataclass(frozen=True)
class ConsoleSession:
    """A signed-in browser: who it acts as, and the token its changes must carry."""

    principal: Principal
    csrf_token: str


def _sha256(token: str) -> str:
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def sign_in(session: Session, api_key: str) -> tuple[str, ConsoleSession] | None:
    """A new session for a valid key: its cookie token and the session; else None."""
    principal = authenticate(session, api_key.strip())
    if principal is None:
        return None
    now = datetime.now(UTC)
    repository.delete_expired_sessions(session, now)
    token, csrf = secrets.token_urlsafe(32), secrets.token_urlsafe(32)
    repository.add_session(
        session,
        UiSession(
            token_sha256=_sha256(token),
            api_key_id=principal.key_id,
            csrf_token=csrf,
            created_at=now,
            expires_at=now + SESSION_TTL,
        ),
    )
    return token, ConsoleSession(principal, csrf)


def sign_out(session: Session, request: Request) -> None:
    """End the request's session (if any) in the database."""
    token = request.cookies.get(COOKIE)
    if token:
        repository.delete_session(session, _sha256(token))


def set_cookie(response: Response, request: Request, token: str) -> None:
    response.set_cookie(
        COOKIE,
        token,
        max_age=int(SESSION_TTL.total_seconds()),
        path="/ui",
        httponly=True,
        samesite="strict",
        secure=request.url.scheme == "https",
    )


def clear_cookie(response: Response) -> None:
    response.delete_cookie(COOKIE, path="/ui", httponly=True, samesite="strict")


def find_session(session: Session, request: Request) -> ConsoleSession | None:
    """The live session of the request's cookie, or None."""
    token = request.cookies.get(COOKIE)
    found = None
    if token:
        found = repository.find_session(session, _sha256(token), datetime.now(UTC))
    # end the lookup's read transaction in this thread (see service.routing)
    session.commit()
    if found is None:
        return None
    row, key = found
    role: Role = "write" if key.role == "write" else "read"
    return ConsoleSession(
        Principal(org_id=key.organization_id, role=role, key_id=key.id), row.csrf_token
    )


def optional_session(request: Request, session: SessionDep) -> ConsoleSession | None:
    """The console session, or None (pages redirect to the sign-in page)."""
    return find_session(session, request)


def require_session(request: Request, session: SessionDep) -> ConsoleSession:
    """The console session; 401 without one."""
    console = find_session(session, request)
    if console is None:
        raise Unauthorized(
            "not signed in to the console (or the session expired): sign in at /ui/login"
        )
    return console


def check_same_origin(request: Request) -> None:
    """403 for a change that another site's page sent (SameSite aside, as defence in depth)."""
    if request.headers.get("sec-fetch-site", "same-origin") not in ("same-origin", "none"):
        raise Forbidden("cross-site request refused")
    origin = request.headers.get("origin")
    if origin is not None and urlsplit(origin).netloc != request.headers.get("host", ""):
        raise Forbidden(f"request from origin {origin!r} refused: not this console's origin")


def check_csrf(request: Request, console: ConsoleSession, form_token: str | None = None) -> None:
    """403 unless the request is same-origin and carries the session's CSRF token."""
    check_same_origin(request)
    presented = request.headers.get(CSRF_HEADER) or form_token or ""
    if not hmac.compare_digest(presented.encode(), console.csrf_token.encode()):
        raise Forbidden(f"missing or wrong CSRF token (send the {CSRF_HEADER} header)")


def require_change(
    request: Request, console: Annotated[ConsoleSession, Depends(require_session)]
) -> ConsoleSession:
    """A session allowed to change data: same origin, CSRF token, a write key."""
    check_csrf(request, console)
    if not console.principal.can_write:
        raise Forbidden("this console session uses a read-only API key; this needs a write key")
    return console


ConsoleSessionDep = Annotated[ConsoleSession, Depends(require_session)]
OptionalSessionDep = Annotated[ConsoleSession | None, Depends(optional_session)]
ChangeSessionDep = Annotated[ConsoleSession, Depends(require_change)]
