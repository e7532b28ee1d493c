"""Sweeps refuse what they cannot do up front, in one line: more workers than the machine holds, a
scheduler address that is not tcp:// or tls:// HOST:PORT, a scheduler that does not answer (refused,
timed out) or a service that is not Dask (tested on the loopback address only); a large sweep shows
its validation's progress."""

from __future__ import annotations

import fcntl
import os
import pty
import socket
import struct
import subprocess
import sys
import termios
import threading
import time
from pathlib import Path

import pytest
import yaml

from tvdcm_ocp.experiments.cli import main
from tvdcm_ocp.experiments.scheduler import SchedulerUnreachable, max_workers, parse_scheduler, probe_scheduler

ROOT = Path(__file__).resolve().parents[1]
BASE = {"kind": "plan", "figures": [], "footsteps": {"generator": {"type": "flat", "n_steps": 2, "stride": 0.2}},
        "planner": {"dt": 0.005}}


def _sweep(n: int = 2, **sweep) -> dict:
    return {"name": "s", "kind": "sweep", "base": BASE,
            "sweep": {"random": {"n": n, "seed": 1, "axes": {"footsteps.generator.stride": {"uniform": [0.1, 0.3]}}},
                      **sweep}}


def _run(tmp_path, capsys, config: dict, *options) -> tuple[int, str]:
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(config))
    status = main(["run", str(tmp_path / "s.yaml"), "--results", str(tmp_path / "r"), "--quiet", *options])
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert not (tmp_path / "r").exists() or not any((tmp_path / "r").rglob("*"))  # nothing written
    return status, err


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_more_workers_than_four_per_core_are_refused_up_front_unless_a_scheduler_runs_them(tmp_path, capsys):
    start = time.perf_counter()
    status, err = _run(tmp_path, capsys, _sweep(), "--workers", "10000")
    assert status == 2 and err.startswith("tvdcm: error: --workers: ") and f"<= {max_workers()}" in err
    assert time.perf_counter() - start < 30  # refused before any worker starts (it died after 2 min of them)
    status, err = _run(tmp_path, capsys, _sweep(workers=max_workers() + 1))
    assert status == 2 and err.startswith("tvdcm: error: sweep.workers: ")
    assert max_workers() == 4 * (os.cpu_count() or 1)


@pytest.mark.parametrize("address", ["nonsense", "unix:///x", "inproc://x", "\n", "tcp://", "tcp://host:0",
                                     "tcp://host:65536", "tcp://host:port", "tcp://a b:1", "ucx://host:8786",
                                     "tcp://[::1]x:8786", "tcp://" + "h" * 300 + ":1"])
def test_scheduler_addresses_that_are_not_tcp_or_tls_host_port_are_refused_in_one_line(tmp_path, capsys, address):
    status, err = _run(tmp_path, capsys, _sweep(), "--scheduler", address)
    assert status == 2 and err.startswith("tvdcm: error: --scheduler: ")
    status, err = _run(tmp_path, capsys, _sweep(scheduler=address))
    assert status == 2 and err.startswith("tvdcm: error: sweep.scheduler: ")


def test_scheduler_addresses_parse_to_scheme_host_and_port():
    assert parse_scheduler("tcp://head-node:8786", "f") == ("tcp", "head-node", 8786)
    assert parse_scheduler("tls://10.0.0.2:9000", "f") == ("tls", "10.0.0.2", 9000)
    assert parse_scheduler("tcp://[::1]:1", "f") == ("tcp", "::1", 1)
    assert parse_scheduler("tcp://host", "f") == ("tcp", "host", 8786)  # Dask's default port
    assert parse_scheduler("tcp://h:65535", "f")[2] == 65535


def test_a_closed_scheduler_port_fails_at_once_saying_the_connection_was_refused(tmp_path, capsys):
    start = time.perf_counter()
    status, err = _run(tmp_path, capsys, _sweep(), "--scheduler", f"tcp://127.0.0.1:{_free_port()}")
    assert status == 1 and err.startswith("tvdcm: failed: scheduler tcp://127.0.0.1:") and "connection refused" in err
    assert time.perf_counter() - start < 15  # it took 20 s


class _Listener:
    """A TCP service on 127.0.0.1 that is not Dask: sends ``banner`` on accepting (or nothing)."""

    def __init__(self, banner: bytes):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(4)
        self.port = self.sock.getsockname()[1]
        self.banner = banner
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            if self.banner:
                conn.sendall(self.banner)
            time.sleep(1.0)
            conn.close()

    def close(self):
        self.sock.close()


def test_a_service_that_is_not_dask_is_named_as_such_and_not_reported_as_out_of_memory(tmp_path, capsys):
    ssh = _Listener(b"SSH-2.0-OpenSSH_9.6p1 Ubuntu-3\r\n")
    try:
        status, err = _run(tmp_path, capsys, _sweep(), "--scheduler", f"tcp://127.0.0.1:{ssh.port}")
    finally:
        ssh.close()
    assert status == 1 and "is not a Dask scheduler" in err and "SSH-2.0-" in err and "memory" not in err


def test_a_service_that_stays_silent_is_given_up_after_the_connect_timeout_with_a_message_saying_so():
    quiet = _Listener(b"")
    try:
        start = time.perf_counter()
        with pytest.raises(SchedulerUnreachable, match=r"no Dask handshake within 0\.5 s"):
            probe_scheduler(f"tcp://127.0.0.1:{quiet.port}", timeout=0.5)
        assert time.perf_counter() - start < 5
    finally:
        quiet.close()


def test_a_large_sweep_shows_the_progress_of_its_validation_on_a_terminal(tmp_path):
    config = tmp_path / "s.yaml"
    config.write_text(yaml.safe_dump(_sweep(n=400)))
    port = _free_port()  # closed: the run ends right after the validation
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # a terminal 100 wide
    proc = subprocess.Popen([sys.executable, "-m", "tvdcm_ocp.experiments.cli", "run", str(config), "--results",
                             str(tmp_path / "r"), "--scheduler", f"tcp://127.0.0.1:{port}"], cwd=ROOT,
                            stdin=follower, stdout=follower, stderr=follower)
    os.close(follower)
    output = b""
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        output += chunk
    proc.wait(timeout=120)
    os.close(leader)
    text = output.decode(errors="replace")
    assert proc.returncode == 1 and "connection refused" in text
    assert "validating" in text and "400/400" in text


def test_a_tls_scheduler_without_dasks_tls_settings_is_one_line_not_a_traceback(tmp_path, capsys):
    quiet = _Listener(b"")
    try:
        status, err = _run(tmp_path, capsys, _sweep(), "--scheduler", f"tls://127.0.0.1:{quiet.port}")
    finally:
        quiet.close()
    assert status == 1 and err.startswith("tvdcm: failed: scheduler tls://127.0.0.1:") and "could not connect" in err
