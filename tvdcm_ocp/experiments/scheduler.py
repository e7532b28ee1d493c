"""Where a sweep runs: how many local workers this machine takes, and which scheduler addresses are
accepted, refused up front in one line, before anything starts.

- :func:`check_workers`: at most :data:`WORKERS_PER_CORE` LocalCluster processes per core (each holds
  ~20 file descriptors and a robot model; 10000 workers died of "too many open files" after minutes);
  with a scheduler the cluster's workers run the cases and the count is not used.
- :func:`parse_scheduler`: ``tcp://HOST:PORT`` or ``tls://HOST:PORT`` only.
- :func:`probe_scheduler`: a connection and the first frame header a Dask scheduler sends, within
  :data:`CONNECT_TIMEOUT_S`: refused, timed out or another service (an SSH banner, which the Dask
  client reads as an exabyte frame length and reports as "out of memory") in one line.
"""

from __future__ import annotations

import ipaddress
import os
import re
import socket
import struct

from tvdcm_ocp.errors import ConfigError, TvdcmError

WORKERS_PER_CORE = 4  # LocalCluster processes per core at most: each holds ~20 file descriptors and a model
CONNECT_TIMEOUT_S = 5.0  # [s] to reach the scheduler and read its first frame header
_HOSTNAME = re.compile(r"(?=.{1,253}$)[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?(\.[A-Za-z0-9]([A-Za-z0-9-]{0,61}"
                       r"[A-Za-z0-9])?)*")
DASK_PORT = 8786


class SchedulerUnreachable(TvdcmError):
    """The scheduler address did not answer as a Dask scheduler (refused, timed out, another service).

    Attributes:
        address: the address tried.
        reason: what happened.
    """

    def __init__(self, address: str, reason: str):
        self.address, self.reason = address, reason
        super().__init__(f"scheduler {address}: {reason}")


def max_workers() -> int:
    """The most LocalCluster workers this machine takes: :data:`WORKERS_PER_CORE` per core."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def check_workers(value, field: str, scheduler: str | None) -> int | None:
    """``value`` (None: one per core) as a worker count in [1, :func:`max_workers`]; with a scheduler
    the workers are the cluster's, and the count is not used. Raises ConfigError(field)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ConfigError(field, f"must be a positive integer, got {str(value)[:40]!r}")
    if scheduler is None and value > max_workers():
        raise ConfigError(field, f"must be <= {max_workers()} ({WORKERS_PER_CORE} per core on this machine's "
                                 f"{os.cpu_count() or 1}), got {value}; give fewer, or --scheduler for a cluster")
    return value


def parse_scheduler(address, field: str) -> tuple[str, str, int] | None:
    """``tcp://HOST:PORT`` or ``tls://HOST:PORT`` (HOST a name, an IPv4 address or [IPv6]; PORT
    1-65535, default 8786) as (scheme, host, port); None for None. Raises ConfigError(field)."""
    if address is None:
        return None
    usage = "must be tcp://HOST:PORT or tls://HOST:PORT, e.g. tcp://head-node:8786"
    if not isinstance(address, str):
        raise ConfigError(field, f"{usage}; got a {type(address).__name__}")
    shown = repr(address if len(address) <= 60 else address[:50] + "...")
    match = re.fullmatch(r"(tcp|tls)://(\[[0-9A-Fa-f:.]+\]|[^\s:/\[\]]+)(?::([0-9]{1,6}))?/?", address)
    if match is None:
        raise ConfigError(field, f"{usage}; got {shown}")
    scheme, host, port = match.group(1), match.group(2), match.group(3)
    try:
        if host.startswith("["):
            ipaddress.IPv6Address(host[1:-1])
            host = host[1:-1]
        elif not re.fullmatch(r"[0-9.]+", host):
            if not _HOSTNAME.fullmatch(host):
                raise ValueError(host)
        else:
            ipaddress.IPv4Address(host)
    except ValueError:
        raise ConfigError(field, f"{usage}; {host[:60]!r} is not a host name or IP address") from None
    port = int(port) if port is not None else DASK_PORT
    if not 1 <= port <= 65535:
        raise ConfigError(field, f"the port must be in 1..65535, got {port}")
    return scheme, host, port


def probe_scheduler(address: str, timeout: float = CONNECT_TIMEOUT_S) -> None:
    """Connect to ``address`` and read the first frame header a Dask scheduler sends on accepting a
    connection (8 bytes, little-endian length of its handshake, a few hundred bytes). Another
    service (an SSH banner read as a frame length is exabytes) or none at all is refused here, in
    ``timeout`` seconds, instead of in the Dask client. Raises SchedulerUnreachable."""
    scheme, host, port = parse_scheduler(address, "--scheduler")
    try:
        conn = socket.create_connection((host, port), timeout=timeout)
    except socket.timeout:
        raise SchedulerUnreachable(address, f"no connection within the connect timeout of {timeout:g} s "
                                            "(host down or port filtered?)") from None
    except ConnectionRefusedError:
        raise SchedulerUnreachable(address, "connection refused: no scheduler listens there "
                                            "(start one with `dask scheduler`, or check the port)") from None
    except OSError as exc:
        raise SchedulerUnreachable(address, f"cannot connect: {exc.strerror or exc}") from None
    if scheme == "tls":  # the client speaks first in TLS: nothing to read before the handshake
        conn.close()
        return
    data = b""
    try:
        conn.settimeout(timeout)
        while len(data) < 8:
            chunk = conn.recv(8 - len(data))
            if not chunk:
                break
            data += chunk
    except socket.timeout:
        pass
    except OSError as exc:
        raise SchedulerUnreachable(address, f"the connection failed: {exc.strerror or exc}") from None
    finally:
        conn.close()
    if len(data) < 8:
        raise SchedulerUnreachable(address, f"a service answers there but sent no Dask handshake within {timeout:g} s; "
                                            "is it a Dask scheduler?")
    length = struct.unpack("<Q", data)[0]
    if not 0 < length <= 1 << 20:
        said = data.decode("ascii", "replace") if all(32 <= b < 127 or b in (9, 10, 13) for b in data) else data.hex()
        raise SchedulerUnreachable(address, f"the service there is not a Dask scheduler (it sent {said.strip()!r})")
