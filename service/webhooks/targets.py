"""Which webhook URLs the server may POST to: never to itself or a link-local service.

A webhook URL is chosen by a client, and the server sends requests to it: without a
check, a write key could make the server call its own loopback ports or a cloud
metadata service (169.254.169.254), a server-side request forgery. The addresses a URL
names, as a literal or through DNS, are checked when it is registered and again before
each delivery (DNS can change meanwhile). Refused: loopback, link-local, unspecified,
multicast and reserved addresses, IPv4-mapped IPv6 forms of them included. Private
networks (10/8, 172.16/12, 192.168/16, fc00::/7) stay allowed: a plant's historian or
alarm system sits on one. ``webhook_allow_local`` lifts the check, for a single-host
set-up whose receiver runs beside the server.
"""

from __future__ import annotations

import ipaddress
import socket
from collections.abc import Callable
from typing import Any
from urllib.parse import urlsplit

Resolver = Callable[..., list[tuple[Any, ...]]]


class TargetRefused(ValueError):
    """The URL names an address the server does not send webhooks to; says which."""


def refused_because(address: str) -> str | None:
    """Why the server must not POST to ``address`` (an IP literal), or None when it may."""
    ip = ipaddress.ip_address(address.split("%", 1)[0])  # an IPv6 zone id is not the address
    if isinstance(ip, ipaddress.IPv6Address) and ip.ipv4_mapped is not None:
        ip = ip.ipv4_mapped
    for kind, flag in (
        ("loopback (this host)", ip.is_loopback),
        ("link-local (a cloud metadata service or this link)", ip.is_link_local),
        ("unspecified", ip.is_unspecified),
        ("multicast", ip.is_multicast),
        ("reserved", ip.is_reserved),
    ):
        if flag:
            return f"{ip} is a {kind} address"
    return None


def check_target(
    url: str, *, allow_local: bool, must_resolve: bool, resolve: Resolver = socket.getaddrinfo
) -> None:
    """Raise ``TargetRefused`` when ``url`` names (or resolves to) a refused address.

    ``must_resolve``: a host name that does not resolve is refused (before a delivery);
    otherwise it is accepted (at registration, when DNS may be down for a while).
    """
    if allow_local:
        return
    parts = urlsplit(url)
    host = parts.hostname
    if not host:
        raise TargetRefused(f"{url!r} names no host")
    try:
        ipaddress.ip_address(host.split("%", 1)[0])
        addresses = [host]
    except ValueError:
        port = parts.port or (443 if parts.scheme == "https" else 80)
        try:
            infos = resolve(host, port, type=socket.SOCK_STREAM)
        except (OSError, UnicodeError) as exc:
            if must_resolve:
                raise TargetRefused(f"host {host!r} does not resolve: {exc}") from None
            return
        addresses = sorted({str(info[4][0]) for info in infos})
    for address in addresses:
        why = refused_because(address)
        if why:
            shown = host if address == host else f"{host} ({address})"
            raise TargetRefused(
                f"webhooks are not sent to {shown}: {why}; the server's operator can allow "
                "local receivers with BCM_WEBHOOK_ALLOW_LOCAL=1"
            )
