"""What a sweep's scheduler address says about who can reach the workers.

Any client that reaches a dask.distributed scheduler can run code on its workers, so a plain
``tcp://`` scheduler is safe only on a trusted network.  ``plain_remote(address)`` is the warning
for a ``tcp://`` (or bare ``host:port``) address whose host is not a loopback address (TLS,
``tls://``, and ``inproc://``/``ucx://`` are left alone); None when there is nothing to say.  The
local cluster's dashboard listens on 127.0.0.1 only (``LOCAL_DASHBOARD``).
"""
from __future__ import annotations

import ipaddress
import socket
from urllib.parse import urlsplit

#: where the local cluster's dashboard listens: this machine only, any free port
LOCAL_DASHBOARD = "127.0.0.1:0"


def _is_loopback(host: str) -> bool:
    if host in ("localhost", ""):
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:  # a name: loopback only if every address it resolves to is
        infos = socket.getaddrinfo(host, None)
    except OSError:
        return False
    return bool(infos) and all(ipaddress.ip_address(i[4][0]).is_loopback for i in infos)


def plain_remote(address: str) -> str | None:
    """The one-line warning for an unencrypted scheduler address off this machine, else None."""
    text = address if "://" in address else f"tcp://{address}"
    parts = urlsplit(text)
    if parts.scheme != "tcp":
        return None
    host = parts.hostname or ""
    if _is_loopback(host):
        return None
    return (f"scheduler {address} is plain tcp:// on a non-loopback address: anyone who reaches "
            "it can run code on its workers; use it on a trusted network only, or a tls:// "
            "scheduler")
