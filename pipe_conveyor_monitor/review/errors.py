"""The review layer's error root."""

from __future__ import annotations

__all__ = ["ReviewError"]


class ReviewError(Exception):
    """A recording, or what a review or replay is asked to do with it, cannot be used; the
    message names the file (or argument) and the problem.
    """
