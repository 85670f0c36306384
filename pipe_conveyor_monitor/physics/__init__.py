"""Physics of the lateral force in a pipe conveyor's vertical section (no ROS in here)."""
