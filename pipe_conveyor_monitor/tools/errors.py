"""Errors of the tools layer, under one base class the command-line programs catch."""

from __future__ import annotations

__all__ = ["ToolError", "ToolInputError"]


class ToolError(Exception):
    """A tool cannot do what it was asked; the message says why."""


class ToolInputError(ToolError):
    """A file given to a tool cannot be used; the message names the file and the problem."""
