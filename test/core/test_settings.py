"""Settings declared once: each node's parameters are its settings class's declarations, and
the values given by name build that class back, group by group, with the types the fields
declare.
"""

from __future__ import annotations

import dataclasses
import enum
from pathlib import Path

import pytest

from pipe_conveyor_monitor.core.settings import (
    SettingValueError,
    declared_settings,
    group,
    setting,
    settings_from,
)
from pipe_conveyor_monitor.nodes.lateral_force_model import ModelNodeSettings
from pipe_conveyor_monitor.nodes.plant_feed import PlantFeedNodeSettings
from pipe_conveyor_monitor.nodes.ros_parameters import node_parameters
from pipe_conveyor_monitor.nodes.strain_sensor_parameters import SourceKind, StrainSensorSettings
from pipe_conveyor_monitor.nodes.supervisor_parameters import SupervisorSettings
from pipe_conveyor_monitor.visualisation.rerun_sink import SinkMode

pytestmark = pytest.mark.unit

NODE_SETTINGS = [StrainSensorSettings, ModelNodeSettings, SupervisorSettings, PlantFeedNodeSettings]


class Colour(enum.Enum):
    RED = "red"
    BLUE = "blue"


@dataclasses.dataclass(frozen=True, kw_only=True)
class Inner:
    period_s: float = setting(1.0, "period of {thing}", "s", 0.0, 10.0, name="period")
    colour: Colour = setting(Colour.RED, "colour")
    names: tuple[str, ...] = setting(("a",), "names")
    folder: Path = setting(Path("out"), "folder")


@dataclasses.dataclass(frozen=True, kw_only=True)
class Outer:
    count: int = setting(3, "count", "1", 0, 9)
    first: Inner = group(Inner, "first.", thing="the first")
    second: Inner = group(lambda: Inner(period_s=2.0), "second.", thing="the second")
    given: str = ""


def test_a_declaration_names_each_setting_after_its_groups_prefix() -> None:
    names = [d.name for d in declared_settings(Outer())]
    assert names == [
        "count",
        "first.period",
        "first.colour",
        "first.names",
        "first.folder",
        "second.period",
        "second.colour",
        "second.names",
        "second.folder",
    ]


def test_a_groups_labels_fill_in_its_texts_and_its_default_is_the_groups() -> None:
    declared = {d.name: d for d in declared_settings(Outer())}
    assert declared["first.period"].spec.description == "period of the first"
    assert declared["second.period"].spec.description == "period of the second"
    assert (declared["first.period"].default, declared["second.period"].default) == (1.0, 2.0)


def test_an_enumerations_choices_are_its_values_and_its_default_is_a_plain_value() -> None:
    declared = {d.name: d for d in declared_settings(Outer())}
    assert declared["first.colour"].spec.choices == ("red", "blue")
    assert declared["first.colour"].default == "red"
    assert declared["first.names"].default == ["a"]
    assert declared["first.folder"].default == "out"


def test_values_by_name_build_the_settings_back_each_in_its_fields_type() -> None:
    built = settings_from(
        Outer,
        {"count": 5, "second.period": 4, "second.colour": "blue", "second.names": ["x", "y"]},
        given="by the caller",
    )
    assert built == Outer(
        count=5,
        second=Inner(period_s=4.0, colour=Colour.BLUE, names=("x", "y")),
        given="by the caller",
    )
    assert isinstance(built.second.period_s, float)


def test_a_setting_not_given_keeps_its_groups_default() -> None:
    assert settings_from(Outer, {}).second.period_s == 2.0


def test_empty_names_and_an_untyped_empty_list_are_no_names() -> None:
    assert settings_from(Outer, {"first.names": [""]}).first.names == ()
    assert settings_from(Outer, {"first.names": None}).first.names == ()


@pytest.mark.parametrize(
    ("name", "value", "expected"),
    [
        ("count", 2.5, "count must be a whole number, got 2.5"),
        ("count", True, "count must be a whole number, got True"),
        ("first.period", "1", "first.period must be a number, got '1'"),
        ("first.colour", "green", "first.colour must be one of red, blue, got 'green'"),
        ("first.names", "a", "first.names must be a list, got 'a'"),
        ("first.folder", 3, "first.folder must be text, got 3"),
    ],
)
def test_a_value_its_setting_cannot_take_is_refused_by_name(
    name: str, value: object, expected: str
) -> None:
    with pytest.raises(SettingValueError) as refused:
        settings_from(Outer, {name: value})
    assert str(refused.value) == expected


def test_a_name_declared_twice_is_refused() -> None:
    @dataclasses.dataclass(frozen=True, kw_only=True)
    class Twice:
        one: Inner = group(Inner)
        two: Inner = group(Inner)

    with pytest.raises(ValueError, match=r"^Twice declares colour, folder, names, period twice$"):
        node_parameters(Twice())


@pytest.mark.parametrize("kind", NODE_SETTINGS, ids=lambda k: k.__name__)
def test_each_nodes_defaults_given_by_name_build_its_default_settings(kind: type) -> None:
    defaults = {d.name: d.default for d in declared_settings(kind())}
    assert settings_from(kind, defaults) == kind()


@pytest.mark.parametrize("kind", NODE_SETTINGS, ids=lambda k: k.__name__)
def test_each_nodes_number_settings_state_their_unit(kind: type) -> None:
    unitless = [
        d.name
        for d in declared_settings(kind())
        if d.kind in (float, int, tuple[float, ...], tuple[int, ...]) and not d.spec.unit
    ]
    assert unitless == []


def test_a_parameter_reaches_the_field_that_declares_it_however_deep() -> None:
    supervisor = settings_from(
        SupervisorSettings,
        {
            "recording.max_total_size": 1024,
            "alarm_server.idle_timeout": 7,
            "forget_gauge_after": 9.0,
            "rerun.mode": "save",
        },
    )
    assert supervisor.recording.files.retention.max_total_bytes == 1024
    assert supervisor.alarm_server.server.idle_timeout_s == 7.0
    assert supervisor.screen.forget_after == 9.0
    assert supervisor.rerun.mode is SinkMode.SAVE
    sensor = settings_from(StrainSensorSettings, {"source": "tdms", "modbus.timeout": 2.0})
    assert sensor.source is SourceKind.TDMS
    assert sensor.modbus.client.connection.timeout_s == 2.0


def test_the_supervisor_keeps_a_plants_recordings_not_the_recorders_unlimited_default() -> None:
    retention = SupervisorSettings().recording.files.retention
    assert retention.max_total_bytes == 10 * 1024**3
    assert retention.max_age_s == 30 * 86400.0


def test_each_feed_quantity_has_its_own_si_unit_and_unit_choices() -> None:
    declared = {d.name: d for d in declared_settings(PlantFeedNodeSettings())}
    assert declared["mass_flow.value"].spec.unit == "kg/s"
    assert declared["mass_flow.unit"].spec.choices == ("kg/s", "t/h")
    assert declared["mass_flow.unit"].default == "kg/s"
    assert declared["particle_size.unit"].spec.choices == ("m", "mm")
    assert declared["belt_speed.source"].spec.description == "where belt_speed comes from"
