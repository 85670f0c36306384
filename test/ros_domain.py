"""The ROS domain of a test session (standard library only: read before rclpy starts)."""

from __future__ import annotations

import os

__all__ = ["pin_worker_to_its_cores", "worker_domain"]


def worker_domain() -> int:
    """This session's ROS domain (1-100): the one it was given (the Makefile's, CI's), else
    one from its process id; each pytest-xdist worker (gw0, gw1, ...) the next one after it,
    so that no two workers' nodes see each other.
    """
    given = os.environ.get("ROS_DOMAIN_ID", "")
    base = int(given) if given.isdigit() and 1 <= int(given) <= 100 else 1 + os.getpid() % 100
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw")
    return (base - 1 + int(worker)) % 100 + 1


def pin_worker_to_its_cores() -> None:
    """A pytest-xdist worker (gw0, gw1, ... of PYTEST_XDIST_WORKER_COUNT) keeps to its share
    of this process's cores, and so do the programs it starts: the timed tests' nodes never
    compete with the CPU line's LAMMPS (which then sizes its MPI ranks to that share).
    """
    worker = os.environ.get("PYTEST_XDIST_WORKER")
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    cores = sorted(os.sched_getaffinity(0))
    if worker is None or count < 2 or len(cores) < count:
        return
    os.sched_setaffinity(0, cores[int(worker.removeprefix("gw")) :: count])
