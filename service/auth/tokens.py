"""API key tokens: ``bcm_<prefix>_<secret>``; only the SHA-256 of the whole token is kept.

The secret has 256 bits of entropy, so a plain (unsalted) SHA-256 is enough: there is no
dictionary to attack. The prefix is visible and indexed, so a lookup needs no scan.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass

TOKEN_SCHEME = "bcm"
_PREFIX_BYTES = 6
_SECRET_BYTES = 32


@dataclass(frozen=True)
class NewToken:
    """A freshly generated key: ``token`` is shown once, the rest is stored."""

    token: str
    prefix: str
    sha256: str


def hash_token(token: str) -> str:
    """Hex SHA-256 of a token."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def generate_token() -> NewToken:
    """A new random key with its lookup prefix and hash."""
    prefix = f"{TOKEN_SCHEME}_{secrets.token_hex(_PREFIX_BYTES)}"
    token = f"{prefix}_{secrets.token_urlsafe(_SECRET_BYTES)}"
    return NewToken(token=token, prefix=prefix, sha256=hash_token(token))


def token_prefix(token: str) -> str | None:
    """The lookup prefix of a presented token, or None when it is not shaped like one."""
    parts = token.split("_", 2)
    if len(parts) != 3 or parts[0] != TOKEN_SCHEME or not parts[2]:
        return None
    if len(parts[1]) != 2 * _PREFIX_BYTES:
        return None
    return f"{parts[0]}_{parts[1]}"


def token_matches(token: str, sha256: str) -> bool:
    """Constant-time comparison of a presented token with a stored hash."""
    return hmac.compare_digest(hash_token(token), sha256)
