"""The site register map, decoded with pymodbus's own converter as a PLC program would: a
block per conveyor laid out as the supervisor's map, an ERROR never shown milder, a short one
held, and nothing made up for what is not known.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import pytest
import yaml
from pymodbus.client import ModbusTcpClient

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.site_state import ConveyorView, GaugeView, SiteSnapshot
from pipe_conveyor_monitor.fieldbus.alarm_registers import Field, WordType
from pipe_conveyor_monitor.fieldbus.site_registers import (
    CONVEYOR_FIELDS,
    CONVEYOR_SLOTS,
    CONVEYOR_STRIDE,
    FIRST_CONVEYOR_ADDRESS,
    GAUGES_PER_CONVEYOR,
    SITE_GAUGE_FIELDS,
    SITE_GAUGE_STRIDE,
    SITE_HEADER_FIELDS,
    SITE_REGISTER_COUNT,
    SiteRegisters,
    site_map_document,
)

pytestmark = pytest.mark.unit

FLOAT32, UINT32 = ModbusTcpClient.DATATYPE.FLOAT32, ModbusTcpClient.DATATYPE.UINT32
MAP_DOCUMENT = Path(__file__).parents[2] / "msg_schemas" / "site_registers.yaml"
OK, WARN, ERROR, STALE = (int(level) for level in Level)

LUMP = ConveyorView(
    name="/conveyor_1",
    level=Level.ERROR,
    message="/conveyor_1/supervisor: overload: absolute_limit on gauge_0",
    statuses={},
    open_incidents=1,
    incident_count=70000,
    predicted_force_n=45.5,
    heartbeat=65537,
    last_heard_s=100.0,
    gauges={
        "gauge_0": GaugeView(force_n=212.5, level=Level.ERROR),
        "gauge_1": GaugeView(force_n=None, level=Level.OK),
    },
)
QUIET = dataclasses.replace(
    LUMP,
    name="/conveyor_2",
    level=Level.OK,
    message="every status OK",
    open_incidents=None,
    incident_count=None,
    predicted_force_n=None,
    heartbeat=4,
    gauges={},
)


def field(registers: Sequence[int], base: int, fields: Sequence[Field], name: str) -> float:
    """A field's value as a PLC decodes it."""
    (found,) = (f for f in fields if f.name == name)
    address = base + found.address
    if found.type is WordType.UINT16:
        return registers[address]
    words = list(registers[address : address + 2])
    kind = FLOAT32 if found.type is WordType.FLOAT32 else UINT32
    value = ModbusTcpClient.convert_from_registers(words, kind)
    assert isinstance(value, (int, float))
    return float(value)


def conveyor(registers: Sequence[int], slot: int, name: str) -> float:
    return field(registers, FIRST_CONVEYOR_ADDRESS + slot * CONVEYOR_STRIDE, CONVEYOR_FIELDS, name)


def gauge(registers: Sequence[int], slot: int, index: int, name: str) -> float:
    base = FIRST_CONVEYOR_ADDRESS + slot * CONVEYOR_STRIDE + 10 + index * SITE_GAUGE_STRIDE
    return field(registers, base, SITE_GAUGE_FIELDS, name)


def snapshot(*views: ConveyorView, level: Level = Level.ERROR) -> SiteSnapshot:
    return SiteSnapshot(level, "", list(views))


def test_each_conveyor_has_its_block_with_its_level_counts_prediction_and_gauges() -> None:
    registers = SiteRegisters(["/conveyor_2"], hold_s=0.0).table(snapshot(LUMP, QUIET), 9, 0.0)
    assert len(registers) == SITE_REGISTER_COUNT
    header = {f.name: field(registers, 0, SITE_HEADER_FIELDS, f.name) for f in SITE_HEADER_FIELDS}
    assert header == {
        "map_version": 1,
        "heartbeat": 9,
        "level": ERROR,
        "held_level": ERROR,
        "conveyor_count": 2,
        "hold_ms": 0,
    }
    # the configured conveyor first, then the found one
    assert conveyor(registers, 0, "level") == OK
    assert conveyor(registers, 1, "level") == ERROR
    assert conveyor(registers, 1, "open_incidents") == 1
    assert conveyor(registers, 1, "incident_count") == 70000
    assert conveyor(registers, 1, "predicted_force") == 45.5
    assert conveyor(registers, 1, "heartbeat") == 1  # 65537 wrapped
    assert conveyor(registers, 1, "flags") == 0b1101
    assert conveyor(registers, 1, "gauge_count") == 2
    assert gauge(registers, 1, 0, "measured_force") == 212.5
    assert gauge(registers, 1, 0, "level") == ERROR
    assert math.isnan(gauge(registers, 1, 1, "measured_force"))


def test_what_is_not_known_is_nan_with_its_flag_bit_clear() -> None:
    registers = SiteRegisters([], hold_s=0.0).table(snapshot(QUIET), 1, 0.0)
    assert math.isnan(conveyor(registers, 0, "predicted_force"))
    assert conveyor(registers, 0, "flags") == 0b0001  # heard; no prediction, no counts
    assert conveyor(registers, 0, "open_incidents") == 0


def test_a_silent_conveyor_is_flagged_and_one_last_heard_in_error_stays_error() -> None:
    silent = dataclasses.replace(
        LUMP,
        message="silent for 4.0 s; last heard in ERROR: ...",
        gauges={"gauge_0": GaugeView(force_n=212.5, level=Level.ERROR)},
    )
    stale = dataclasses.replace(QUIET, level=Level.STALE, message="silent for 4.0 s")
    registers = SiteRegisters([], hold_s=0.0).table(snapshot(silent, stale), 1, 0.0)
    assert (conveyor(registers, 0, "level"), int(conveyor(registers, 0, "flags")) & 0b10) == (
        ERROR,
        2,
    )
    assert (conveyor(registers, 1, "level"), int(conveyor(registers, 1, "flags")) & 0b10) == (
        STALE,
        2,
    )
    assert gauge(registers, 0, 0, "level") == ERROR


def test_a_short_error_stays_in_the_held_levels_for_the_hold() -> None:
    site = SiteRegisters([], hold_s=5.0)
    site.table(snapshot(LUMP), 1, 100.0)
    cleared = dataclasses.replace(
        LUMP, level=Level.OK, gauges={"gauge_0": GaugeView(force_n=40.0, level=Level.OK)}
    )
    site.table(snapshot(cleared, level=Level.OK), 2, 100.3)  # an ERROR of 0.3 s
    during = site.table(snapshot(cleared, level=Level.OK), 3, 105.2)
    assert (conveyor(during, 0, "level"), conveyor(during, 0, "held_level")) == (OK, ERROR)
    assert (gauge(during, 0, 0, "level"), gauge(during, 0, 0, "held_level")) == (OK, ERROR)
    assert field(during, 0, SITE_HEADER_FIELDS, "held_level") == ERROR
    after = site.table(snapshot(cleared, level=Level.OK), 4, 105.4)
    assert conveyor(after, 0, "held_level") == OK


def test_slots_are_fixed_and_what_does_not_fit_is_named() -> None:
    site = SiteRegisters([], hold_s=0.0)
    many = [dataclasses.replace(QUIET, name=f"/c{k:02d}") for k in range(CONVEYOR_SLOTS + 1)]
    wide = dataclasses.replace(
        LUMP,
        name="/c00",
        gauges={f"g{k}": GaugeView(1.0, Level.OK) for k in range(GAUGES_PER_CONVEYOR + 1)},
    )
    site.table(snapshot(wide, *many[1:]), 1, 0.0)
    slots = site.slots()
    assert slots.names == [f"/c{k:02d}" for k in range(CONVEYOR_SLOTS)]
    assert slots.unmapped == [f"/c{CONVEYOR_SLOTS:02d}", f"/c00 g{GAUGES_PER_CONVEYOR}"]
    # a conveyor gone from the snapshot keeps its slot, its block empty
    registers = site.table(snapshot(many[5]), 2, 0.0)
    assert conveyor(registers, 5, "flags") == 0b0001
    assert conveyor(registers, 0, "flags") == 0


@pytest.mark.parametrize("section", ["header", "conveyors", "gauges"])
def test_the_documented_map_is_the_map_the_code_encodes(section: str) -> None:
    documented = yaml.safe_load(MAP_DOCUMENT.read_text("utf-8"))
    assert documented == site_map_document()
    block = {
        "header": (documented["header"], "address", FIRST_CONVEYOR_ADDRESS),
        "conveyors": (documented["conveyors"]["fields"], "offset", 10),
        "gauges": (documented["conveyors"]["gauges"]["fields"], "offset", SITE_GAUGE_STRIDE),
    }
    fields, key, limit = block[section]
    used = [a for f in fields for a in range(f[key], f[key] + f["registers"])]
    assert len(used) == len(set(used))  # no two fields share a register
    assert max(used) < limit
    gauges = documented["conveyors"]["gauges"]
    assert gauges["first_offset"] + gauges["slots"] * gauges["stride"] <= CONVEYOR_STRIDE
