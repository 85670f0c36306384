"""The ROS domain of a test session (standard library only: read before rclpy starts)."""

from __future__ import annotations

import os

__all__ = ["worker_domain"]


def worker_domain() -> int:
    """This session's ROS domain (1-100): the one it was given (the Makefile's, CI's), else
    one from its process id; each pytest-xdist worker (gw0, gw1, ...) the next one after it,
    so that no two workers' nodes see each other.
    """
    given = os.environ.get("ROS_DOMAIN_ID", "")
    base = int(given) if given.isdigit() and 1 <= int(given) <= 100 else 1 + os.getpid() % 100
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw")
    return (base - 1 + int(worker)) % 100 + 1
