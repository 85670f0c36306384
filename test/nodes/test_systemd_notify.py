"""Under systemd (``Type=notify``, ``WatchdogSec=``) a node says it is ready once, feeds the
watchdog from its spinning loop, and stops feeding it when its executor hangs: the
datagrams are read from a ``NOTIFY_SOCKET`` this test binds.
"""

from __future__ import annotations

import itertools
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from processes import REPO, wait_for_handler

pytestmark = pytest.mark.process

WATCHDOG_S = 1.0


@pytest.fixture
def notify_socket(tmp_path: Path) -> Iterator[tuple[socket.socket, Path]]:
    path = tmp_path / "notify"
    with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as listening:
        listening.bind(str(path))
        yield listening, path


def received(listening: socket.socket, until: float) -> list[tuple[float, str]]:
    """Every datagram until the monotonic time ``until``, with when it came."""
    found = []
    while (left := until - time.monotonic()) > 0:
        listening.settimeout(left)
        try:
            data = listening.recv(256)
        except TimeoutError:
            break
        found.append((time.monotonic(), data.decode("ascii")))
    return found


def test_ready_once_the_watchdog_fed_and_starved_when_the_executor_hangs(
    tmp_path: Path, notify_socket: tuple[socket.socket, Path]
) -> None:
    listening, path = notify_socket
    node = subprocess.Popen(
        [sys.executable, str(REPO / "test" / "hanging_node.py")],
        cwd=tmp_path,
        env=os.environ
        | {
            "PYTHONPATH": str(REPO),
            "NOTIFY_SOCKET": str(path),
            "WATCHDOG_USEC": str(int(WATCHDOG_S * 1e6)),
        },
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        wait_for_handler(node, signal.SIGTERM)
        spinning = received(listening, time.monotonic() + 3.0)
        (tmp_path / "hang").touch()
        hung_at = time.monotonic()
        hanging = received(listening, hung_at + 3 * WATCHDOG_S)
        assert node.poll() is None  # alive but hung: what only the watchdog can tell
        node.kill()  # as systemd does when the watchdog starves
        node.communicate(timeout=30)
    finally:
        if node.poll() is None:
            node.kill()
            node.communicate(timeout=10)
    states = [state for _, state in spinning]
    assert states[0] == "READY=1"
    assert states.count("READY=1") == 1
    pings = [t for t, state in spinning if state == "WATCHDOG=1"]
    assert len(pings) >= 4  # every half period (0.5 s) in 3 s
    # systemd kills when a period passes without one: every gap stays well inside it
    assert max(b - a for a, b in itertools.pairwise(pings)) < WATCHDOG_S
    late = [t for t, state in hanging if state == "WATCHDOG=1" and t > hung_at + 0.2]
    assert late == []  # the hung executor feeds no more
