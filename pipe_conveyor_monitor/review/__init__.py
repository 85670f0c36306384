"""Incident review from recordings: reading MCAP files, the report, plots, what-ifs (no ROS)."""
