"""Review and calibration tools (command-line programs; no ROS needed to run them)."""
