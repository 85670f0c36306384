"""Lateral-force monitor for the vertical section of a pipe belt conveyor."""

__version__ = "0.1.0"
"""The package version (as package.xml and setup.py state it; a test holds them equal)."""
