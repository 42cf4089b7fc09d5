"""What a sweep's scheduler address says about who can reach the workers.

Any client that reaches a dask.distributed scheduler can run code on its workers, so a plain
``tcp://`` scheduler is safe only on a trusted network.  ``plain_remote(address)`` is the warning
for a ``tcp://`` (or bare ``host:port``) address whose host is not a loopback address (TLS,
``tls://``, and ``inproc://``/``ucx://`` are left alone); None when there is nothing to say.  The
local cluster's dashboard listens on 127.0.0.1 only (``LOCAL_DASHBOARD``).  ``tls_security`` is the
``distributed.Security`` of a ``tls://`` scheduler (mutual TLS: the CA, the client's certificate
and key), required for one.
"""
from __future__ import annotations

import ipaddress
import socket
from urllib.parse import urlsplit

from cosim.core.errors import InputError
from cosim.core.extras import missing_extra
from cosim.core.limits import regular_file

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


#: the certificate files of a ``tls://`` scheduler: [sweep] tls key -> ``cosim sweep`` option
TLS_OPTIONS = {"ca_file": "--tls-ca-file", "cert": "--tls-cert", "key": "--tls-key"}


def tls_security(address: str | None, tls: dict | None):
    """The ``distributed.Security`` of a ``tls://`` scheduler from its certificate files
    (``tls``: ``ca_file``, the CA that signed the cluster's certificates; ``cert`` and ``key``,
    this client's certificate and private key, PEM), None for any other scheduler.  InputError
    (one line) for a tls:// address without all three, for certificates without a tls://
    address, or for a file that is not a readable regular file."""
    given = {k: v for k, v in (tls or {}).items() if v}
    if not (address or "").startswith("tls://"):
        if given:
            raise InputError(f"TLS certificates ({', '.join(TLS_OPTIONS[k] for k in given)}) "
                             f"need a tls:// scheduler, got {address or 'the local cluster'}")
        return None
    missing = [opt for k, opt in TLS_OPTIONS.items() if k not in given]
    if missing:
        raise InputError(f"scheduler {address} is tls:// and needs certificates: "
                         f"{', '.join(missing)} missing (or [sweep] tls = {{ ca_file, cert, key }})")
    for k, path in given.items():
        regular_file(path, f"TLS {k.replace('_', ' ')}", "COSIM_MAX_SCENARIO_BYTES")
    try:
        from distributed.security import Security
    except ModuleNotFoundError as exc:
        if missing_extra(exc) is None:
            raise
        raise InputError(missing_extra(exc)) from None
    return Security(tls_ca_file=str(given["ca_file"]), tls_client_cert=str(given["cert"]),
                    tls_client_key=str(given["key"]), require_encryption=True)
