"""Errors of the tools layer: bad files given on the command line."""

from __future__ import annotations

__all__ = ["ToolInputError"]


class ToolInputError(Exception):
    """A file given to a tool cannot be used; the message names the file and the problem."""
