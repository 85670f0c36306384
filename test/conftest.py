"""Test session set-up: DDS confined to loopback in a domain of this run, before any rclpy
initialisation; and the ``ros`` fixture (context, executor, nodes, clean shutdown).
"""

from __future__ import annotations

import os
import sys

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)
os.environ["ROS_DOMAIN_ID"] = str(1 + os.getpid() % 100)
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)  # the venv holds the ROS packages

from collections.abc import Iterator

import pytest
from ros_harness import RosHarness


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    """A fresh rclpy context with its own executor; everything is shut down afterwards."""
    with RosHarness() as harness:
        yield harness
