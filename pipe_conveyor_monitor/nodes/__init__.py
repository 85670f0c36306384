"""rclpy nodes: thin shells that wire parameters, topics and timers to the pure modules."""
