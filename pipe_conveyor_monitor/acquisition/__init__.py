"""Acquisition: bridge sources and the signal chain from bridge reading to force (no ROS)."""
