"""What acquisition refuses, one exception class each.

Every class derives from :class:`AcquisitionError`, so the strain_sensor node catches that
one and reports the class by name; the message carries the offending values.
"""

from __future__ import annotations

__all__ = [
    "AcquisitionError",
    "ChainSettingsError",
    "SampleShapeError",
    "ScenarioError",
    "SourceConfigError",
    "TareFileError",
    "TareRefusedError",
]


class AcquisitionError(ValueError):
    """Settings or samples the acquisition cannot use."""


class ChainSettingsError(AcquisitionError):
    """Settings the signal chain cannot be built from (bridge, filter, decimation, force
    calibration), e.g. a cut-off at or above the Nyquist frequency.
    """


class SampleShapeError(AcquisitionError):
    """A block of samples whose shape does not match its stamps or the chain's channels."""


class SourceConfigError(AcquisitionError):
    """A source cannot start from its settings (a missing file, an unknown channel, ...)."""


class ScenarioError(SourceConfigError):
    """A scenario file that cannot be used, with the entry and the reason."""


class TareRefusedError(AcquisitionError):
    """The strain window cannot serve as the unloaded zero (too short or not steady)."""


class TareFileError(AcquisitionError):
    """A kept tare file that cannot be used (unreadable, not a tare, malformed)."""
