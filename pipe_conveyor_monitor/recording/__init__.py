"""Recording: every topic to MCAP files as rosbag2 writes them (no ROS imports)."""
