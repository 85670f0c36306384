"""Health and overload classification (no ROS in here)."""
