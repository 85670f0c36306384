"""Lateral-force monitor for the vertical section of a pipe belt conveyor."""
