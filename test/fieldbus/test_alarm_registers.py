"""The alarm register map, decoded with pymodbus's own converter as a PLC program would."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

import pytest
import yaml
from pymodbus.client import ModbusTcpClient

from pipe_conveyor_monitor.core.levels import Level, rolled_up
from pipe_conveyor_monitor.detection.overload import Incident, Rule
from pipe_conveyor_monitor.fieldbus.alarm_registers import (
    FIRST_GAUGE_ADDRESS,
    FIRST_STATION_ADDRESS,
    GAUGE_SLOTS,
    GAUGE_STRIDE,
    MAP_VERSION,
    REGISTER_COUNT,
    STATION_FIELDS,
    AlarmSnapshot,
    HealthBit,
    LevelHold,
    Slots,
    StationSnapshot,
    alarm_snapshot,
    encode,
    register_map_document,
)

pytestmark = pytest.mark.unit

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
    slots: Slots | None = None,
    heartbeat: int = 7,
    incident_count: int | None = None,
    saturated: Sequence[str] = (),
    level: Level = Level.OK,
    health: Sequence[HealthBit] = (),
) -> list[int]:
    return encode(
        alarm_snapshot(
            heartbeat=heartbeat,
            level=level,
            open_incidents=incidents,
            incident_count=len(incidents) if incident_count is None else incident_count,
            predicted=predicted,
            measured={"gauge_0": 30.0, "gauge_1": 40.25} if measured is None else measured,
            slots=slots or Slots(["gauge_0", "gauge_1"]),
            saturated=saturated,
            health=health,
            hold_s=5.0,
        )
    )


def incident(rule: Rule, subject: str) -> Incident:
    return Incident(rule=rule, subject=subject, start=1.0, limit=1.2, peak=1.4)


def test_a_quiet_belt_reads_ok_with_its_forces_and_the_prediction() -> None:
    registers = table()
    assert len(registers) == REGISTER_COUNT
    assert registers[0:4] == [MAP_VERSION, 7, 0, 0]  # version, heartbeat, level OK, none open
    assert uint32(registers, 4) == 0
    assert registers[6:8] == [2, 1]  # two gauges, a prediction received
    assert float32(registers, 8) == 27.5
    assert registers[10:16] == [0] * 6
    assert registers[16:25] == [0] * 8 + [5000]  # held levels, health, the hold in ms
    assert float32(registers, FIRST_GAUGE_ADDRESS) == 30.0
    assert float32(registers, FIRST_GAUGE_ADDRESS + GAUGE_STRIDE) == 40.25
    assert gauge(registers, 0)[2:11] == [0, 0, 0, 0, 1, 0, 0, 0, 0]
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
        level=Level.ERROR,  # detection's roll-up, as the detector makes it
    )
    assert registers[2:4] == [2, 4]  # the level given and four open
    assert uint32(registers, 4) == 9
    # absolute_limit, exceeds_prediction, overfeed, oversize, stale_measurement, stale_prediction
    assert registers[10:16] == [2, 1, 1, 0, 0, 3]
    assert registers[16:23] == registers[2:3] + registers[10:16]  # held as live, unheld
    assert gauge(registers, 0)[2:6] == [0, 0, 0, 0]
    assert gauge(registers, 1)[2:6] == [2, 2, 1, 0]  # rolled up, absolute, relative, stale


def test_a_stale_gauge_in_overload_reads_error_and_is_flagged_stale() -> None:
    registers = table(
        [incident(Rule.ABSOLUTE_LIMIT, "gauge_0"), incident(Rule.STALE_MEASUREMENT, "gauge_0")],
        level=Level.ERROR,
    )
    assert gauge(registers, 0)[2:7] == [2, 2, 0, 3, 0b101]  # ERROR over STALE; flag bit 2
    stale_only = table([incident(Rule.STALE_MEASUREMENT, "gauge_1")], level=Level.WARN)
    assert gauge(stale_only, 1)[2:7] == [3, 0, 0, 3, 0b101]


def test_the_health_bits_say_what_keeps_the_belt_from_being_watched() -> None:
    registers = table(health=[HealthBit.FEED_SOURCE_DOWN, HealthBit.SUITE_NODE_MISSING])
    assert registers[23] == 0b100001
    assert [bit.name for bit in HealthBit] == [
        "FEED_SOURCE_DOWN",
        "PREDICTION_STALE",
        "MEASUREMENT_STALE",
        "RECORDING_FAILING",
        "INPUTS_REFUSED",
        "SUITE_NODE_MISSING",
    ]


def test_a_short_overload_is_held_for_the_hold_while_the_live_level_follows_it() -> None:
    hold = LevelHold(5.0)
    spike = [incident(Rule.ABSOLUTE_LIMIT, "gauge_0")]
    held_levels = []
    for now, incidents, level in (
        (10.0, [], Level.OK),
        (10.2, spike, Level.ERROR),  # a 0.3 s spike
        (10.5, [], Level.OK),
        (15.4, [], Level.OK),
        (15.6, [], Level.OK),  # the spike, over at 10.5 s, left the window at 15.5 s
    ):
        registers = hold.apply(table(incidents, level=level), now)
        live = (registers[2], registers[10], gauge(registers, 0)[2], gauge(registers, 0)[3])
        held = (registers[16], registers[17], gauge(registers, 0)[7], gauge(registers, 0)[8])
        assert live == (int(level),) * 4
        held_levels.append(held)
    assert held_levels == [(0,) * 4, (2,) * 4, (2,) * 4, (2,) * 4, (0,) * 4]


def test_the_hold_ranks_an_error_above_stale_above_warn_and_restarts_if_time_goes_back() -> None:
    hold = LevelHold(5.0)
    stale = [incident(Rule.STALE_PREDICTION, "prediction")]
    warn = [incident(Rule.OVERFEED, "feed")]
    error = [incident(Rule.ABSOLUTE_LIMIT, "gauge_0")]
    assert hold.apply(table(stale, level=Level.STALE), 1.0)[16] == 3
    assert hold.apply(table(warn, level=Level.WARN), 2.0)[16] == 3  # stale outranks warn
    assert hold.apply(table(error, level=Level.ERROR), 3.0)[16] == 2
    assert hold.apply(table(stale, level=Level.STALE), 4.0)[16] == 2  # error outranks stale
    assert hold.apply(table(level=Level.OK), 1.0)[16] == 0  # the clock went back
    assert LevelHold(0.0).apply(table(error, level=Level.ERROR), 1.0)[16] == 2


def test_a_value_not_known_yet_is_nan_with_its_flag_clear() -> None:
    registers = table(measured={"gauge_1": 12.0}, predicted=None)
    assert registers[7] == 0
    assert math.isnan(float32(registers, 8))
    assert math.isnan(float32(registers, FIRST_GAUGE_ADDRESS))
    assert gauge(registers, 0)[6] == 0
    assert gauge(registers, 1)[6] == 1


def test_a_saturated_gauge_is_flagged() -> None:
    assert gauge(table(saturated=["gauge_1"]), 1)[6] == 0b011


def test_counters_wrap_and_a_force_beyond_float32_reads_as_infinity() -> None:
    registers = table(
        heartbeat=65536 + 5, incident_count=2**32 + 70000, measured={"gauge_0": -1e300}
    )
    assert registers[1] == 5
    assert uint32(registers, 4) == 70000
    assert float32(registers, FIRST_GAUGE_ADDRESS) == -math.inf


def test_slots_are_fixed_configured_first_then_as_learnt_and_32_at_most() -> None:
    slots = Slots(["roller_2", "roller_1"])
    slots.add(["roller_1", "learnt_a"])
    assert slots.names == ["roller_2", "roller_1", "learnt_a"]
    slots.add(f"extra_{k}" for k in range(GAUGE_SLOTS))
    assert len(slots.names) == GAUGE_SLOTS
    assert slots.unmapped == ["extra_29", "extra_30", "extra_31"]
    slots.add(["extra_30"])
    assert slots.unmapped == ["extra_29", "extra_30", "extra_31"]


def test_a_gauge_learnt_from_traffic_takes_the_next_slot() -> None:
    slots = Slots([])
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


def station_snapshot(incidents: Sequence[Incident], station: StationSnapshot) -> AlarmSnapshot:
    """A supervisor with no gauges yet, ``incidents`` open, and ``station``'s block."""
    return alarm_snapshot(
        heartbeat=1,
        level=rolled_up(i.level for i in incidents),
        open_incidents=incidents,
        incident_count=len(incidents),
        predicted=27.5,
        measured={},
        slots=Slots([]),
        saturated=(),
        station=station,
    )


def test_the_station_block_holds_its_rules_levels_and_its_pattern() -> None:
    rotation = incident(Rule.BELT_ROTATION, "station_3")
    snapshot = station_snapshot(
        [rotation],
        StationSnapshot(
            judged=True,
            strongest=2,
            overlap_offset=0.75,
            imbalance=0.125,
            mean_force=45.0,
            net_force=5.625,
        ),
    )
    registers = encode(snapshot)
    block = {f.name: f for f in STATION_FIELDS}

    def at(name: str) -> int:
        return registers[FIRST_STATION_ADDRESS + block[name].address]

    assert (at("level"), at("level_belt_rotation"), at("level_station_imbalance")) == (1, 1, 0)
    assert (at("flags"), at("strongest")) == (0b11, 2)
    banded = dataclasses.replace(snapshot.station, band_on=True)  # type: ignore[type-var]
    flags = encode(dataclasses.replace(snapshot, station=banded))[FIRST_STATION_ADDRESS + 6]
    assert flags == 0b111  # the band holds: roller_out_of_band is on
    assert float32(registers, FIRST_STATION_ADDRESS + 8) == 0.75
    assert float32(registers, FIRST_STATION_ADDRESS + 10) == 0.125
    assert float32(registers, FIRST_STATION_ADDRESS + 12) == 45.0
    unknown = dataclasses.replace(snapshot, station=None)
    assert encode(unknown)[FIRST_STATION_ADDRESS:] == [0] * 16  # no station: all 0


def test_a_station_with_no_pattern_yet_shows_nan_and_flags_it() -> None:
    registers = table()
    assert registers[FIRST_STATION_ADDRESS:] == [0] * 16
    snapshot = alarm_snapshot(
        heartbeat=1,
        level=Level.OK,
        open_incidents=[],
        incident_count=0,
        predicted=None,
        measured={},
        slots=Slots([]),
        saturated=(),
        station=StationSnapshot(
            judged=False,
            strongest=0,
            overlap_offset=None,
            imbalance=None,
            mean_force=None,
            net_force=None,
        ),
    )
    registers = encode(snapshot)
    assert registers[FIRST_STATION_ADDRESS + 6] == 0b01
    assert math.isnan(float32(registers, FIRST_STATION_ADDRESS + 8))


def test_a_rollers_station_rules_show_in_its_gauges_level_and_the_stations() -> None:
    """gauge_drift or roller_out_of_band on a roller has no register of its own: its gauge's
    level and the station's carry it, and the belt turning shows in belt_rotation's.
    """
    drifting = incident(Rule.GAUGE_DRIFT, "gauge_1")
    registers = table([drifting])
    assert gauge(registers, 1)[2] == Level.WARN  # level
    assert gauge(registers, 0)[2] == Level.OK
    turning = incident(Rule.BELT_ROTATION_RATE, "station_3")
    snapshot = station_snapshot(
        [turning],
        StationSnapshot(
            judged=True,
            strongest=1,
            overlap_offset=0.2,
            imbalance=0.1,
            mean_force=45.0,
            net_force=4.5,
        ),
    )
    block = encode(snapshot)[FIRST_STATION_ADDRESS:]
    assert (block[0], block[2], block[3]) == (Level.WARN, Level.WARN, Level.OK)
    out_of_band = dataclasses.replace(
        snapshot,
        rule_levels={},
        station=dataclasses.replace(snapshot.station, level=Level.WARN),  # type: ignore[type-var]
    )
    assert encode(out_of_band)[FIRST_STATION_ADDRESS] == Level.WARN
