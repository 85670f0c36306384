"""The alarm register map: what the control system reads from the supervisor, as 16-bit
Modbus registers. Pure: a snapshot of detection in, register words out.

One table, read alike as holding registers (function 3) and input registers (function 4),
addresses from 0. A header (:data:`HEADER_FIELDS`) holds the heartbeat, the level of
detection's parts rolled up, the incident counters, the prediction, the level of each rule
over every subject and the suite's health bits (:class:`HealthBit`); a block of
:data:`GAUGE_STRIDE` registers per gauge slot (:data:`GAUGE_FIELDS`, from
:data:`FIRST_GAUGE_ADDRESS`) holds that gauge's last measured force and its rules' levels;
the station block (:data:`STATION_FIELDS`, from :data:`FIRST_STATION_ADDRESS`) the
station's rules' levels and its pattern.
Levels are DiagnosticStatus's numbers (0 OK, 1 WARN, 2 ERROR, 3 STALE), rolled up as
ros/diagnostics' aggregator rolls them (:func:`~..core.levels.rolled_up`: a stale part
never hides an ERROR). Every level register has a held twin (``held_...``): the most severe
level it showed over the last ``hold`` seconds (:class:`LevelHold`), so that a PLC polling
slower than an overload lasts still sees it. 32-bit values take two registers, high word
first, each register big-endian (the Modbus convention, pymodbus's default); a force not
known yet is NaN, and its flag bit says so. The map is documented in
``msg_schemas/alarm_registers.yaml`` (a test holds that file to these tables).
"""

from __future__ import annotations

import bisect
import dataclasses
import enum
import math
import struct
from collections.abc import Collection, Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from pipe_conveyor_monitor.core.levels import HOLD_SEVERITY, Level, rolled_up
from pipe_conveyor_monitor.detection.overload import Incident, Rule

__all__ = [
    "FIRST_GAUGE_ADDRESS",
    "FIRST_STATION_ADDRESS",
    "GAUGE_FIELDS",
    "GAUGE_SLOTS",
    "GAUGE_STRIDE",
    "HEADER_FIELDS",
    "MAP_VERSION",
    "READ_FUNCTIONS",
    "REGISTER_COUNT",
    "STATION_FIELDS",
    "AlarmSnapshot",
    "Field",
    "HealthBit",
    "LevelHold",
    "Slots",
    "StationSnapshot",
    "WordType",
    "alarm_snapshot",
    "encode",
    "field_rows",
    "held_field",
    "held_pairs",
    "place",
    "register_map_document",
]

MAP_VERSION = 3
"""Raised whenever an address or a meaning changes, so a PLC program can check it."""
GAUGE_SLOTS = 32
FIRST_GAUGE_ADDRESS = 32
GAUGE_STRIDE = 16
FIRST_STATION_ADDRESS = FIRST_GAUGE_ADDRESS + GAUGE_SLOTS * GAUGE_STRIDE
STATION_SIZE = 16
REGISTER_COUNT = FIRST_STATION_ADDRESS + STATION_SIZE
GAUGE_RULES = (Rule.ABSOLUTE_LIMIT, Rule.EXCEEDS_PREDICTION, Rule.STALE_MEASUREMENT)
STATION_RULES = (Rule.BELT_ROTATION, Rule.STATION_IMBALANCE)
ALSO = {Rule.BELT_ROTATION: " (and belt_rotation_rate)"}
"""Rules whose level register also shows another rule's."""
HEADER_RULES = (
    Rule.ABSOLUTE_LIMIT,
    Rule.EXCEEDS_PREDICTION,
    Rule.OVERFEED,
    Rule.OVERSIZE,
    Rule.STALE_MEASUREMENT,
    Rule.STALE_PREDICTION,
)
"""The rules with a level register of their own in the header (a station's are in the
station block, and in ``level`` and ``held_level``)."""
WRAP_16, WRAP_32 = 1 << 16, 1 << 32
FLOAT32_MAX = struct.unpack(">f", b"\x7f\x7f\xff\xff")[0]


class WordType(enum.Enum):
    """How a value is laid out in registers."""

    UINT16 = "uint16"
    UINT32 = "uint32"
    FLOAT32 = "float32"

    @property
    def registers(self) -> int:
        """Registers one value takes."""
        return 1 if self is WordType.UINT16 else 2


@dataclasses.dataclass(frozen=True)
class Field:
    """One value of the map: its address (or offset in a gauge block), name, type, unit and
    meaning.
    """

    address: int
    name: str
    type: WordType
    unit: str
    description: str


class HealthBit(enum.IntEnum):
    """Bits of the header's ``health`` register: what keeps the belt from being watched."""

    FEED_SOURCE_DOWN = 0
    """plant_feed reports its PLC (or another feed source) down."""
    PREDICTION_STALE = 1
    """No prediction for longer than stale_timeout (stale_prediction open)."""
    MEASUREMENT_STALE = 2
    """Some gauge's measured force is older than stale_timeout (stale_measurement open)."""
    RECORDING_FAILING = 3
    """The recorder cannot write (disk full, permissions): nothing new is kept."""
    INPUTS_REFUSED = 4
    """Inputs were refused within input_fault_hold (malformed, off the clock, foreign)."""
    SUITE_NODE_MISSING = 5
    """A node of the suite stopped reporting on /diagnostics."""


HEALTH_BITS_TEXT = "; ".join(f"bit {bit.value}: {bit.name.lower()}" for bit in HealthBit)


def _rule_level_field(address: int, rule: Rule, over: str, *, held: bool = False) -> Field:
    if held:
        return Field(
            address,
            f"held_level_{rule.value}",
            WordType.UINT16,
            "1",
            f"most severe level_{rule.value} of the last hold_ms",
        )
    return Field(
        address,
        f"level_{rule.value}",
        WordType.UINT16,
        "1",
        f"level of the {rule.value} rule{ALSO.get(rule, '')} {over} (0 or {int(rule.level)})",
    )


def held_field(address: int) -> Field:
    """The held twin of a block's ``level`` register, at ``address``."""
    return Field(
        address,
        "held_level",
        WordType.UINT16,
        "1",
        "most severe level of the last hold_ms (ERROR over STALE over WARN over OK)",
    )


HEADER_FIELDS: tuple[Field, ...] = (
    Field(0, "map_version", WordType.UINT16, "1", f"this map's version ({MAP_VERSION})"),
    Field(
        1,
        "heartbeat",
        WordType.UINT16,
        "1",
        "counts the supervisor's diagnostic periods, wrapping from 65535 to 0: a count that "
        "stops means a dead or hung monitor",
    ),
    Field(
        2,
        "level",
        WordType.UINT16,
        "1",
        "detection's parts (each gauge, the prediction, the feed) rolled up: the worst of "
        "OK, WARN, ERROR over the live parts, STALE only when every part is stale, at least "
        "WARN when some are",
    ),
    Field(3, "open_incidents", WordType.UINT16, "1", "incidents open now"),
    Field(
        4,
        "incident_count",
        WordType.UINT32,
        "1",
        "incidents opened since the supervisor started (a change means a new one)",
    ),
    Field(6, "gauge_count", WordType.UINT16, "1", "gauge slots in use"),
    Field(7, "flags", WordType.UINT16, "1", "bit 0: a prediction has been received"),
    Field(8, "predicted_force", WordType.FLOAT32, "N", "latest predicted force (NaN: none yet)"),
    *(_rule_level_field(10 + k, rule, "over its subjects") for k, rule in enumerate(HEADER_RULES)),
    held_field(16),
    *(_rule_level_field(17 + k, rule, "", held=True) for k, rule in enumerate(HEADER_RULES)),
    Field(23, "health", WordType.UINT16, "1", HEALTH_BITS_TEXT),
    Field(
        24,
        "hold_ms",
        WordType.UINT16,
        "ms",
        "how long the held levels hold (alarm_server.hold; 0: they are the live ones)",
    ),
)

GAUGE_FIELDS: tuple[Field, ...] = (
    Field(
        0,
        "measured_force",
        WordType.FLOAT32,
        "N",
        "the gauge's latest measured force used by detection (NaN: none yet); whether it is "
        "current is its level_stale_measurement",
    ),
    Field(
        2,
        "level",
        WordType.UINT16,
        "1",
        "every rule's incidents on the gauge rolled up (a station roller's gauge_drift and "
        "roller_out_of_band too), as level",
    ),
    *(_rule_level_field(3 + k, rule, "on this gauge") for k, rule in enumerate(GAUGE_RULES)),
    Field(
        6,
        "flags",
        WordType.UINT16,
        "1",
        "bit 0: a measurement has been received; bit 1: the strain_sensor reports the "
        "gauge saturated (the force is the converter's full scale, not the load); bit 2: "
        "the measured force is stale",
    ),
    held_field(7),
    *(_rule_level_field(8 + k, rule, "", held=True) for k, rule in enumerate(GAUGE_RULES)),
)


STATION_FIELDS: tuple[Field, ...] = (
    Field(
        0,
        "level",
        WordType.UINT16,
        "1",
        "the station's rules rolled up, its rollers' gauge_drift and roller_out_of_band "
        "with them, as level",
    ),
    held_field(1),
    *(_rule_level_field(2 + k, rule, "on the station") for k, rule in enumerate(STATION_RULES)),
    *(_rule_level_field(4 + k, rule, "", held=True) for k, rule in enumerate(STATION_RULES)),
    Field(
        6,
        "flags",
        WordType.UINT16,
        "1",
        "bit 0: a station is configured; bit 1: its pattern is judged now (every roller heard, "
        "the belt carrying at least station.min_mean_force); bit 2: its rollers' learned band "
        "holds now (roller_out_of_band is on)",
    ),
    Field(
        7,
        "strongest",
        WordType.UINT16,
        "1",
        "the roller pressing most above the ring's median, its position in station.gauges "
        "from 1 (0: no pattern)",
    ),
    Field(
        8,
        "overlap_offset",
        WordType.FLOAT32,
        "rad",
        "the overlap's angle from its set place, signed (NaN: no roller stands out, or no pattern)",
    ),
    Field(
        10,
        "imbalance",
        WordType.FLOAT32,
        "1",
        "the net radial force over the rollers' mean force (NaN: no pattern)",
    ),
    Field(12, "mean_force", WordType.FLOAT32, "N", "the rollers' mean force (NaN: no pattern)"),
    Field(14, "net_force", WordType.FLOAT32, "N", "the net radial force (NaN: no pattern)"),
)


@dataclasses.dataclass(frozen=True, kw_only=True)
class StationSnapshot:
    """What the station block holds: whether the pattern is judged, the roller pressing
    most (its position from 1; 0: none), the overlap's offset (rad), the imbalance (1), the
    mean and net forces (N); None where not known.
    """

    judged: bool
    strongest: int
    overlap_offset: float | None
    imbalance: float | None
    mean_force: float | None
    net_force: float | None
    level: Level = Level.OK
    """Every station rule's incidents on the station and on its rollers, rolled up."""
    band_on: bool = False
    """Its rollers' learned band holds at the feed now."""


class Slots:
    """Name -> slot, fixed for the process: the configured names first, in their order, then
    names learnt from traffic as they first appear; beyond ``capacity`` a name has no slot
    (:attr:`unmapped`). ``kind`` says what is slotted (gauge, conveyor), for messages.
    """

    def __init__(
        self, configured: Sequence[str], capacity: int = GAUGE_SLOTS, kind: str = "gauge"
    ) -> None:
        self.capacity = capacity
        self.kind = kind
        self.names: list[str] = []
        self.unmapped: list[str] = []
        self.add(configured)

    def add(self, names: Iterable[str]) -> None:
        """Give each new name the next free slot, if any."""
        for name in names:
            if name in self.names or name in self.unmapped:
                continue
            (self.names if len(self.names) < self.capacity else self.unmapped).append(name)


@dataclasses.dataclass(frozen=True, kw_only=True)
class AlarmSnapshot:
    """The values the registers hold: per-rule and per-gauge levels, forces in N."""

    heartbeat: int
    level: Level
    open_incidents: int
    incident_count: int
    predicted: float | None
    rule_levels: Mapping[Rule, Level]
    gauges: Sequence[str]
    measured: Mapping[str, float]
    gauge_levels: Mapping[tuple[str, Rule], Level]
    """Each subject's level per rule open on it."""
    saturated: Collection[str]
    health: Collection[HealthBit] = ()
    hold_s: float = 0.0
    station: StationSnapshot | None = None
    """The station's pattern (None: no station configured)."""


def alarm_snapshot(
    *,
    heartbeat: int,
    level: Level,
    open_incidents: Sequence[Incident],
    incident_count: int,
    predicted: float | None,
    measured: Mapping[str, float],
    slots: Slots,
    saturated: Collection[str],
    health: Collection[HealthBit] = (),
    hold_s: float = 0.0,
    station: StationSnapshot | None = None,
) -> AlarmSnapshot:
    """Detection's state now, laid out for the map: ``level``, detection's parts rolled up;
    learnt gauges in ``measured`` get slots.
    """
    slots.add(measured)
    rule_levels: dict[Rule, Level] = {}
    gauge_levels: dict[tuple[str, Rule], Level] = {}
    for incident in open_incidents:
        rule = incident.rule
        rule_levels[rule] = max(rule_levels.get(rule, Level.OK), incident.level)
        gauge_levels[(incident.subject, rule)] = incident.level
    return AlarmSnapshot(
        heartbeat=heartbeat,
        level=level,
        open_incidents=len(open_incidents),
        incident_count=incident_count,
        predicted=predicted,
        rule_levels=rule_levels,
        gauges=tuple(slots.names),
        measured=dict(measured),
        gauge_levels=gauge_levels,
        saturated=frozenset(saturated),
        health=frozenset(health),
        hold_s=hold_s,
        station=station,
    )


def encode(snapshot: AlarmSnapshot) -> list[int]:
    """The :data:`REGISTER_COUNT` register words of ``snapshot``; each held level equal to
    its live one (:class:`LevelHold` holds them).
    """
    registers = [0] * REGISTER_COUNT
    header: dict[str, float] = {
        "map_version": MAP_VERSION,
        "heartbeat": snapshot.heartbeat % WRAP_16,
        "level": int(snapshot.level),
        "open_incidents": min(snapshot.open_incidents, WRAP_16 - 1),
        "incident_count": snapshot.incident_count % WRAP_32,
        "gauge_count": len(snapshot.gauges),
        "flags": int(snapshot.predicted is not None),
        "predicted_force": math.nan if snapshot.predicted is None else snapshot.predicted,
        "held_level": int(snapshot.level),
        "health": sum(1 << bit for bit in snapshot.health),
        "hold_ms": min(round(snapshot.hold_s * 1000.0), WRAP_16 - 1),
    }
    for rule in HEADER_RULES:
        header[f"level_{rule.value}"] = int(snapshot.rule_levels.get(rule, Level.OK))
        header[f"held_level_{rule.value}"] = header[f"level_{rule.value}"]
    place(registers, 0, HEADER_FIELDS, header)
    for slot, gauge in enumerate(snapshot.gauges):
        force = snapshot.measured.get(gauge)
        levels = {rule: snapshot.gauge_levels.get((gauge, rule), Level.OK) for rule in GAUGE_RULES}
        stale = levels[Rule.STALE_MEASUREMENT] is not Level.OK
        on_gauge = [lv for (subject, _), lv in snapshot.gauge_levels.items() if subject == gauge]
        level = int(rolled_up(lv for lv in on_gauge if lv is not Level.OK))
        values: dict[str, float] = {
            "measured_force": math.nan if force is None else force,
            "level": level,
            "held_level": level,
            "flags": int(force is not None)
            | int(gauge in snapshot.saturated) << 1
            | int(stale) << 2,
        }
        for rule, rule_level in levels.items():
            values[f"level_{rule.value}"] = values[f"held_level_{rule.value}"] = int(rule_level)
        place(registers, FIRST_GAUGE_ADDRESS + slot * GAUGE_STRIDE, GAUGE_FIELDS, values)
    if snapshot.station is not None:
        place(registers, FIRST_STATION_ADDRESS, STATION_FIELDS, _station_values(snapshot))
    return registers


def _station_values(snapshot: AlarmSnapshot) -> dict[str, float]:
    """The station block's values (its rules' levels from the open incidents)."""
    station = snapshot.station
    assert station is not None
    levels = {rule: snapshot.rule_levels.get(rule, Level.OK) for rule in STATION_RULES}
    turning = snapshot.rule_levels.get(Rule.BELT_ROTATION_RATE, Level.OK)
    levels[Rule.BELT_ROTATION] = rolled_up(
        lv for lv in (levels[Rule.BELT_ROTATION], turning) if lv is not Level.OK
    )
    level = int(rolled_up(lv for lv in (*levels.values(), station.level) if lv is not Level.OK))
    values: dict[str, float] = {
        "level": level,
        "held_level": level,
        "flags": 1 | int(station.judged) << 1 | int(station.band_on) << 2,
        "strongest": station.strongest,
    }
    for name in ("overlap_offset", "imbalance", "mean_force", "net_force"):
        value = getattr(station, name)
        values[name] = math.nan if value is None else value
    for rule, rule_level in levels.items():
        values[f"level_{rule.value}"] = values[f"held_level_{rule.value}"] = int(rule_level)
    return values


HeldPairs = tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]
"""The addresses of every live level register and, in the same order, of its held twin."""


def held_pairs(blocks: Iterable[tuple[int, Sequence[Field]]]) -> HeldPairs:
    """(live, held) addresses of every level register and its held twin in ``blocks``
    (each a base address and the fields at offsets from it).
    """
    pairs = [
        (live.address + base, held.address + base)
        for base, fields in blocks
        for live in fields
        if live.name == "level" or live.name.startswith("level_")
        for held in fields
        if held.name == f"held_{live.name}"
    ]
    live, held = zip(*pairs, strict=True)
    return np.asarray(live, dtype=np.intp), np.asarray(held, dtype=np.intp)


ALARM_LEVELS = held_pairs(
    (
        (0, HEADER_FIELDS),
        *((FIRST_GAUGE_ADDRESS + k * GAUGE_STRIDE, GAUGE_FIELDS) for k in range(GAUGE_SLOTS)),
        (FIRST_STATION_ADDRESS, STATION_FIELDS),
    )
)
_SEVERITY = np.zeros(WRAP_16, dtype=np.uint8)
for _level, _rank in HOLD_SEVERITY.items():
    _SEVERITY[int(_level)] = _rank
_LEVEL_OF_SEVERITY = np.asarray(sorted(HOLD_SEVERITY, key=HOLD_SEVERITY.__getitem__))


class LevelHold:
    """Fills each held level register (of ``levels``: the alarm map's unless told) with the
    most severe level its live twin showed over the last ``hold_s`` seconds (ERROR over
    STALE over WARN over OK): a 0.3 s overload stays in the held registers for ``hold_s``
    whatever the PLC's poll. Times are the caller's clock (s); a clock that goes back starts
    the hold afresh.
    """

    def __init__(self, hold_s: float, levels: HeldPairs = ALARM_LEVELS) -> None:
        self.hold_s = hold_s
        self._live, self._held = levels
        self._times: list[float] = []
        self._severities: list[npt.NDArray[np.uint8]] = []

    def apply(self, registers: list[int], now: float) -> list[int]:
        """``registers`` (a table from :func:`encode`, shown from ``now`` on) with its held
        levels filled in.
        """
        if self._times and now < self._times[-1]:
            self._times, self._severities = [], []
        table = np.asarray(registers, dtype=np.int64)
        self._times.append(now)
        self._severities.append(_SEVERITY[table[self._live]])
        # the oldest table kept is the one in force when the window began
        first = max(bisect.bisect_right(self._times, now - self.hold_s) - 1, 0)
        del self._times[:first], self._severities[:first]
        worst = np.max(np.stack(self._severities), axis=0)
        table[self._held] = _LEVEL_OF_SEVERITY[worst]
        return [int(word) for word in table]


def place(
    registers: list[int], base: int, fields: Sequence[Field], values: Mapping[str, float]
) -> None:
    """Write each of ``fields`` (at offsets from ``base``) into ``registers`` from ``values``,
    laid out as its type says.
    """
    for field in fields:
        address, value = base + field.address, values[field.name]
        match field.type:
            case WordType.UINT16:
                registers[address] = int(value)
            case WordType.UINT32:
                registers[address : address + 2] = divmod(int(value), WRAP_16)
            case WordType.FLOAT32:
                registers[address : address + 2] = _float32_words(value)


def _float32_words(value: float) -> tuple[int, int]:
    """IEEE 754 single precision, high word first; beyond its range, infinity of the same
    sign (as a float32 conversion rounds it; :func:`struct.pack` would raise).
    """
    if math.isfinite(value) and abs(value) > FLOAT32_MAX:
        value = math.copysign(math.inf, value)
    high, low = struct.unpack(">HH", struct.pack(">f", value))
    return high, low


READ_FUNCTIONS = {"3": "read holding registers", "4": "read input registers (same table)"}
"""The functions a map is read with, as the register documents list them."""


def field_rows(fields: Sequence[Field], key: str) -> list[dict[str, Any]]:
    """``fields`` as a register document lists them, the address under ``key`` (address,
    or offset in a block).
    """
    return [
        {
            key: f.address,
            "name": f.name,
            "type": f.type.value,
            "registers": f.type.registers,
            "unit": f.unit,
            "description": f.description,
        }
        for f in fields
    ]


def register_map_document() -> dict[str, Any]:
    """The map as ``msg_schemas/alarm_registers.yaml`` documents it."""
    return {
        "map_version": MAP_VERSION,
        "register_count": REGISTER_COUNT,
        "functions": READ_FUNCTIONS,
        "levels": {int(level): level.name for level in Level},
        "header": field_rows(HEADER_FIELDS, "address"),
        "gauges": {
            "first_address": FIRST_GAUGE_ADDRESS,
            "stride": GAUGE_STRIDE,
            "slots": GAUGE_SLOTS,
            "fields": field_rows(GAUGE_FIELDS, "offset"),
        },
        "station": {
            "first_address": FIRST_STATION_ADDRESS,
            "fields": field_rows(STATION_FIELDS, "offset"),
        },
    }
