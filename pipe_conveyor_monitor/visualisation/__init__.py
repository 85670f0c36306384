"""Visualisation: the monitor's signals streamed to the rerun viewer (no ROS imports)."""
