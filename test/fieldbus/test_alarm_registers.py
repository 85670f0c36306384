"""The alarm register map, decoded with pymodbus's own converter as a PLC program would."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import pytest
import yaml
from pymodbus.client import ModbusTcpClient

from pipe_conveyor_monitor.detection.overload import Incident, Rule
from pipe_conveyor_monitor.fieldbus.alarm_registers import (
    FIRST_GAUGE_ADDRESS,
    GAUGE_SLOTS,
    GAUGE_STRIDE,
    REGISTER_COUNT,
    GaugeSlots,
    alarm_snapshot,
    encode,
    register_map_document,
)

FLOAT32, UINT32 = ModbusTcpClient.DATATYPE.FLOAT32, ModbusTcpClient.DATATYPE.UINT32
MAP_DOCUMENT = Path(__file__).parents[2] / "msg_schemas" / "alarm_registers.yaml"


def float32(registers: Sequence[int], address: int) -> float:
    value = ModbusTcpClient.convert_from_registers(list(registers[address : address + 2]), FLOAT32)
    assert isinstance(value, float)
    return value


def uint32(registers: Sequence[int], address: int) -> int:
    value = ModbusTcpClient.convert_from_registers(list(registers[address : address + 2]), UINT32)
    assert isinstance(value, int)
    return value


def gauge(registers: Sequence[int], slot: int) -> list[int]:
    start = FIRST_GAUGE_ADDRESS + slot * GAUGE_STRIDE
    return list(registers[start : start + GAUGE_STRIDE])


def table(
    incidents: Sequence[Incident] = (),
    *,
    measured: dict[str, float] | None = None,
    predicted: float | None = 27.5,
    slots: GaugeSlots | None = None,
    heartbeat: int = 7,
    incident_count: int | None = None,
    saturated: Sequence[str] = (),
) -> list[int]:
    return encode(
        alarm_snapshot(
            heartbeat=heartbeat,
            open_incidents=incidents,
            incident_count=len(incidents) if incident_count is None else incident_count,
            predicted=predicted,
            measured={"gauge_0": 30.0, "gauge_1": 40.25} if measured is None else measured,
            slots=slots or GaugeSlots(["gauge_0", "gauge_1"]),
            saturated=saturated,
        )
    )


def incident(rule: Rule, subject: str) -> Incident:
    return Incident(rule=rule, subject=subject, start=1.0, limit=1.2, peak=1.4)


def test_a_quiet_belt_reads_ok_with_its_forces_and_the_prediction() -> None:
    registers = table()
    assert len(registers) == REGISTER_COUNT
    assert registers[0:4] == [1, 7, 0, 0]  # version, heartbeat, level OK, none open
    assert uint32(registers, 4) == 0
    assert registers[6:8] == [2, 1]  # two gauges, a prediction received
    assert float32(registers, 8) == 27.5
    assert registers[10:16] == [0] * 6
    assert float32(registers, FIRST_GAUGE_ADDRESS) == 30.0
    assert float32(registers, FIRST_GAUGE_ADDRESS + GAUGE_STRIDE) == 40.25
    assert gauge(registers, 0)[2:7] == [0, 0, 0, 0, 1]
    assert gauge(registers, 2) == [0] * GAUGE_STRIDE  # an unused slot


def test_each_open_incident_sets_its_rule_and_its_gauge_at_the_rules_level() -> None:
    registers = table(
        [
            incident(Rule.EXCEEDS_PREDICTION, "gauge_1"),
            incident(Rule.ABSOLUTE_LIMIT, "gauge_1"),
            incident(Rule.OVERFEED, "feed"),
            incident(Rule.STALE_PREDICTION, "prediction"),
        ],
        incident_count=9,
    )
    assert registers[2:4] == [3, 4]  # the worst level (STALE) and four open
    assert uint32(registers, 4) == 9
    # absolute_limit, exceeds_prediction, overfeed, oversize, stale_measurement, stale_prediction
    assert registers[10:16] == [2, 1, 1, 0, 0, 3]
    assert gauge(registers, 0)[2:6] == [0, 0, 0, 0]
    assert gauge(registers, 1)[2:6] == [2, 2, 1, 0]  # worst, absolute, relative, stale


def test_a_value_not_known_yet_is_nan_with_its_flag_clear() -> None:
    registers = table(measured={"gauge_1": 12.0}, predicted=None)
    assert registers[7] == 0
    assert math.isnan(float32(registers, 8))
    assert math.isnan(float32(registers, FIRST_GAUGE_ADDRESS))
    assert gauge(registers, 0)[6] == 0
    assert gauge(registers, 1)[6] == 1


def test_a_saturated_gauge_is_flagged() -> None:
    assert gauge(table(saturated=["gauge_1"]), 1)[6] == 0b11


def test_counters_wrap_and_a_force_beyond_float32_reads_as_infinity() -> None:
    registers = table(
        heartbeat=65536 + 5, incident_count=2**32 + 70000, measured={"gauge_0": -1e300}
    )
    assert registers[1] == 5
    assert uint32(registers, 4) == 70000
    assert float32(registers, FIRST_GAUGE_ADDRESS) == -math.inf


def test_slots_are_fixed_configured_first_then_as_learnt_and_32_at_most() -> None:
    slots = GaugeSlots(["roller_2", "roller_1"])
    slots.add(["roller_1", "learnt_a"])
    assert slots.names == ["roller_2", "roller_1", "learnt_a"]
    slots.add(f"extra_{k}" for k in range(GAUGE_SLOTS))
    assert len(slots.names) == GAUGE_SLOTS
    assert slots.unmapped == ["extra_29", "extra_30", "extra_31"]
    slots.add(["extra_30"])
    assert slots.unmapped == ["extra_29", "extra_30", "extra_31"]


def test_a_gauge_learnt_from_traffic_takes_the_next_slot() -> None:
    slots = GaugeSlots([])
    registers = table(measured={"b": 2.0, "a": 1.0}, slots=slots)
    assert slots.names == ["b", "a"]
    assert registers[6] == 2
    assert float32(registers, FIRST_GAUGE_ADDRESS) == 2.0


@pytest.mark.parametrize("section", ["header", "gauges"])
def test_the_documented_map_is_the_map_the_code_encodes(section: str) -> None:
    documented = yaml.safe_load(MAP_DOCUMENT.read_text("utf-8"))
    assert documented == register_map_document()
    fields = documented["header"] if section == "header" else documented["gauges"]["fields"]
    key = "address" if section == "header" else "offset"
    limit = FIRST_GAUGE_ADDRESS if section == "header" else GAUGE_STRIDE
    used = [a for f in fields for a in range(f[key], f[key] + f["registers"])]
    assert len(used) == len(set(used))  # no two fields share a register
    assert max(used) < limit
