"""The site register map: the site node's state as 16-bit Modbus registers, for PLCs and
SCADA without OPC UA. Pure: a :class:`~..detection.site_state.SiteSnapshot` in, register
words out.

Laid out as the supervisor's map (:mod:`alarm_registers`) is, and with its conventions:
one table read alike by functions 3 and 4, levels as DiagnosticStatus numbers with a held
twin each, 32-bit values high word first, NaN and a flag bit for a value not known. A header
(:data:`SITE_HEADER_FIELDS`) holds the map version, the heartbeat, the site's level and
the conveyor count; a block of :data:`CONVEYOR_STRIDE` registers per conveyor slot (from
:data:`FIRST_CONVEYOR_ADDRESS`; :data:`CONVEYOR_FIELDS`) holds that conveyor's level,
incident counters, prediction and heartbeat, with a block of
:data:`SITE_GAUGE_STRIDE` registers per gauge (:data:`SITE_GAUGE_FIELDS`) for
:data:`GAUGES_PER_CONVEYOR` gauges. Conveyors keep their slot for the process: those named
in the site's ``conveyors`` first, then as found. Documented in
``msg_schemas/site_registers.yaml`` (a test holds that file to these tables).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.site_state import ConveyorView, SiteSnapshot
from pipe_conveyor_monitor.fieldbus.alarm_registers import (
    READ_FUNCTIONS,
    WRAP_16,
    WRAP_32,
    Field,
    LevelHold,
    Slots,
    WordType,
    field_rows,
    held_field,
    held_pairs,
    place,
)

__all__ = [
    "CONVEYOR_FIELDS",
    "CONVEYOR_SLOTS",
    "CONVEYOR_STRIDE",
    "FIRST_CONVEYOR_ADDRESS",
    "GAUGES_PER_CONVEYOR",
    "SITE_GAUGE_FIELDS",
    "SITE_GAUGE_STRIDE",
    "SITE_HEADER_FIELDS",
    "SITE_MAP_VERSION",
    "SITE_REGISTER_COUNT",
    "SiteRegisters",
    "site_map_document",
]

SITE_MAP_VERSION = 1
"""Raised whenever an address or a meaning changes, so a PLC program can check it."""
CONVEYOR_SLOTS = 16
FIRST_CONVEYOR_ADDRESS = 16
CONVEYOR_STRIDE = 48
GAUGES_PER_CONVEYOR = 8
FIRST_GAUGE_OFFSET = 10
SITE_GAUGE_STRIDE = 4
SITE_REGISTER_COUNT = FIRST_CONVEYOR_ADDRESS + CONVEYOR_SLOTS * CONVEYOR_STRIDE


def _level(address: int, what: str) -> Field:
    return Field(address, "level", WordType.UINT16, "1", what)


SITE_HEADER_FIELDS: tuple[Field, ...] = (
    Field(0, "map_version", WordType.UINT16, "1", f"this map's version ({SITE_MAP_VERSION})"),
    Field(
        1,
        "heartbeat",
        WordType.UINT16,
        "1",
        "counts the site's discovery periods, wrapping from 65535 to 0: a count that stops "
        "means a dead or hung site node",
    ),
    _level(2, "the conveyors rolled up (STALE: none found yet, or every one silent)"),
    held_field(3),
    Field(4, "conveyor_count", WordType.UINT16, "1", "conveyor slots in use"),
    Field(
        5,
        "hold_ms",
        WordType.UINT16,
        "ms",
        "how long the held levels hold (alarm_server.hold; 0: they are the live ones)",
    ),
)

CONVEYOR_FIELDS: tuple[Field, ...] = (
    _level(
        0,
        "the conveyor's statuses rolled up; STALE when silent for stale_after or its "
        "supervisor is (never heard, or silent), except ERROR when last heard in ERROR",
    ),
    held_field(1),
    Field(
        2,
        "flags",
        WordType.UINT16,
        "1",
        "bit 0: heard at least once; bit 1: silent now (no status for stale_after); bit 2: "
        "its supervisor's prediction is known; bit 3: its supervisor's incident counts are "
        "known",
    ),
    Field(3, "open_incidents", WordType.UINT16, "1", "its supervisor's incidents open now"),
    Field(
        4,
        "incident_count",
        WordType.UINT32,
        "1",
        "incidents its supervisor opened since it started (a change means a new one)",
    ),
    Field(
        6,
        "predicted_force",
        WordType.FLOAT32,
        "N",
        "its supervisor's latest predicted force (NaN: none yet)",
    ),
    Field(
        8,
        "heartbeat",
        WordType.UINT16,
        "1",
        "statuses the site heard from it, wrapping from 65535 to 0",
    ),
    Field(9, "gauge_count", WordType.UINT16, "1", "gauge blocks in use"),
)

SITE_GAUGE_FIELDS: tuple[Field, ...] = (
    Field(
        0,
        "measured_force",
        WordType.FLOAT32,
        "N",
        "the gauge's latest force (the supervisor's, else the strain sensor's; NaN: none)",
    ),
    _level(
        2,
        "the gauge's strain sensor status and its supervisor's rules on it rolled up; "
        "stale with a silent conveyor or supervisor (ERROR stays ERROR)",
    ),
    held_field(3),
)


def _gauge_base(slot: int, gauge: int) -> int:
    return (
        FIRST_CONVEYOR_ADDRESS
        + slot * CONVEYOR_STRIDE
        + FIRST_GAUGE_OFFSET
        + gauge * SITE_GAUGE_STRIDE
    )


SITE_LEVELS = held_pairs(
    (
        (0, SITE_HEADER_FIELDS),
        *(
            (FIRST_CONVEYOR_ADDRESS + k * CONVEYOR_STRIDE, CONVEYOR_FIELDS)
            for k in range(CONVEYOR_SLOTS)
        ),
        *(
            (_gauge_base(k, g), SITE_GAUGE_FIELDS)
            for k in range(CONVEYOR_SLOTS)
            for g in range(GAUGES_PER_CONVEYOR)
        ),
    )
)


class SiteRegisters:
    """The site's table over time: conveyor and gauge slots fixed as they appear, held
    levels held for ``hold_s``.
    """

    def __init__(self, configured: Sequence[str], hold_s: float) -> None:
        self.conveyors = Slots(configured, CONVEYOR_SLOTS, "conveyor")
        self._gauges: dict[str, Slots] = {}
        self._hold = LevelHold(hold_s, SITE_LEVELS)

    def slots(self) -> Slots:
        """The conveyors on the map, and what is not on it: conveyors beyond the slots and
        gauges beyond a conveyor's (``<conveyor> <gauge>``).
        """
        shown = Slots([], CONVEYOR_SLOTS, "conveyor or gauge")
        shown.names = list(self.conveyors.names)
        shown.unmapped = list(self.conveyors.unmapped) + [
            f"{conveyor} {gauge}"
            for conveyor, gauges in self._gauges.items()
            for gauge in gauges.unmapped
        ]
        return shown

    def table(self, snapshot: SiteSnapshot, heartbeat: int, now: float) -> list[int]:
        """The :data:`SITE_REGISTER_COUNT` words for ``snapshot`` shown from ``now`` (s, the
        caller's clock), ``heartbeat`` the site's count of periods.
        """
        views = {view.name: view for view in snapshot.conveyors}
        self.conveyors.add(views)
        registers = [0] * SITE_REGISTER_COUNT
        place(
            registers,
            0,
            SITE_HEADER_FIELDS,
            {
                "map_version": SITE_MAP_VERSION,
                "heartbeat": heartbeat % WRAP_16,
                "level": int(snapshot.level),
                "held_level": int(snapshot.level),
                "conveyor_count": len(self.conveyors.names),
                "hold_ms": min(round(self._hold.hold_s * 1000.0), WRAP_16 - 1),
            },
        )
        for slot, name in enumerate(self.conveyors.names):
            view = views.get(name)
            if view is not None:
                self._place_conveyor(registers, slot, view)
        return self._hold.apply(registers, now)

    def _place_conveyor(self, registers: list[int], slot: int, view: ConveyorView) -> None:
        gauges = self._gauges.setdefault(view.name, Slots([], GAUGES_PER_CONVEYOR, "gauge"))
        gauges.add(view.gauges)
        silent = view.last_heard_s is None or view.message.startswith("silent")
        flags = (
            int(view.last_heard_s is not None)
            | int(silent) << 1
            | int(view.predicted_force_n is not None) << 2
            | int(view.incident_count is not None) << 3
        )
        place(
            registers,
            FIRST_CONVEYOR_ADDRESS + slot * CONVEYOR_STRIDE,
            CONVEYOR_FIELDS,
            {
                "level": int(view.level),
                "held_level": int(view.level),
                "flags": flags,
                "open_incidents": min(view.open_incidents or 0, WRAP_16 - 1),
                "incident_count": (view.incident_count or 0) % WRAP_32,
                "predicted_force": math.nan
                if view.predicted_force_n is None
                else view.predicted_force_n,
                "heartbeat": view.heartbeat % WRAP_16,
                "gauge_count": len(gauges.names),
            },
        )
        for index, gauge in enumerate(gauges.names):
            gauge_view = view.gauges.get(gauge)
            if gauge_view is None:
                continue
            level = int(gauge_view.level)
            force = gauge_view.force_n
            place(
                registers,
                _gauge_base(slot, index),
                SITE_GAUGE_FIELDS,
                {
                    "measured_force": math.nan if force is None else force,
                    "level": level,
                    "held_level": level,
                },
            )


def site_map_document() -> dict[str, Any]:
    """The map as ``msg_schemas/site_registers.yaml`` documents it."""
    return {
        "map_version": SITE_MAP_VERSION,
        "register_count": SITE_REGISTER_COUNT,
        "functions": READ_FUNCTIONS,
        "levels": {int(level): level.name for level in Level},
        "header": field_rows(SITE_HEADER_FIELDS, "address"),
        "conveyors": {
            "first_address": FIRST_CONVEYOR_ADDRESS,
            "stride": CONVEYOR_STRIDE,
            "slots": CONVEYOR_SLOTS,
            "fields": field_rows(CONVEYOR_FIELDS, "offset"),
            "gauges": {
                "first_offset": FIRST_GAUGE_OFFSET,
                "stride": SITE_GAUGE_STRIDE,
                "slots": GAUGES_PER_CONVEYOR,
                "fields": field_rows(SITE_GAUGE_FIELDS, "offset"),
            },
        },
    }
