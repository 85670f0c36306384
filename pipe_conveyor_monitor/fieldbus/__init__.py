"""Fieldbus: what the control system (PLC, SCADA) reads from the monitor (no ROS imports)."""
