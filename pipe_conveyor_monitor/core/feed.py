"""The three quantities the plant's feed is made of: their names, SI units and topics."""

from __future__ import annotations

import enum

from pipe_conveyor_monitor.core.topics import BELT_SPEED, MASS_FLOW, PARTICLE_SIZE

__all__ = ["BELT_SPEED_RANGE", "FeedQuantity"]

BELT_SPEED_RANGE = (0.01, 20.0)
"""The belt speeds (m/s) the suite takes, as parameters or on ``belt/speed``: from a crawl to
the fastest pipe conveyors."""


class FeedQuantity(enum.Enum):
    """A quantity of the feed, named as its parameters are (``particle_size.source``...)."""

    PARTICLE_SIZE = "particle_size"
    MASS_FLOW = "mass_flow"
    BELT_SPEED = "belt_speed"

    @property
    def unit(self) -> str:
        """Its SI unit, as on its topic."""
        return _UNITS[self]

    @property
    def topic(self) -> str:
        """Its topic, relative (msg_schemas/topics.yaml)."""
        return _TOPICS[self]


_UNITS = {
    FeedQuantity.PARTICLE_SIZE: "m",
    FeedQuantity.MASS_FLOW: "kg/s",
    FeedQuantity.BELT_SPEED: "m/s",
}
_TOPICS = {
    FeedQuantity.PARTICLE_SIZE: PARTICLE_SIZE.name,
    FeedQuantity.MASS_FLOW: MASS_FLOW.name,
    FeedQuantity.BELT_SPEED: BELT_SPEED.name,
}
