"""Scenario files: the format, and a named error for each way to get it wrong."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipe_conveyor_monitor.acquisition.errors import ScenarioError
from pipe_conveyor_monitor.acquisition.sources.scenario import (
    EventKind,
    load_scenario,
    scenario_from_mapping,
)

pytestmark = pytest.mark.unit

SCENARIOS = Path(__file__).parents[3] / "config" / "scenarios"
SHIPPED = SCENARIOS / "oversize_lumps.yaml"


def test_the_shipped_scenarios_load_and_use_every_event_kind_between_them() -> None:
    kinds = {e.kind for path in SCENARIOS.glob("*.yaml") for e in load_scenario(path).events}
    assert kinds == set(EventKind)
    scenario = load_scenario(SHIPPED)
    assert scenario.duration == 40.0
    assert {event.kind for event in scenario.events} == {
        kind for kind in EventKind if not kind.needs_station and kind is not EventKind.ZERO_DRIFT
    }
    lump = scenario.of_kind(EventKind.LUMP)[0]
    assert (lump.start, lump.duration, lump.magnitude, lump.gauges) == (22.0, 3.0, 40.0, None)


def test_the_feed_holds_each_step_until_the_next() -> None:
    scenario = load_scenario(SHIPPED)
    assert scenario.feed_at(19.9) == scenario.feed[0]
    step = scenario.feed_at(20.0)
    assert step is not None
    assert step.particle_size == 0.08
    assert scenario_from_mapping({"duration": 1.0}).feed_at(0.5) is None


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ([], "a scenario is a mapping"),
        ({"duration": 0.0}, "duration must be > 0"),
        ({"duration": 5.0, "speed": 2}, r"unknown key\(s\) \['speed'\]"),
        (
            {"duration": 5.0, "feed": [{"time": 0.0, "particle_size": 0.03}]},
            r"feed\[0\]: missing \['mass_flow'\]",
        ),
        (
            {"duration": 5.0, "feed": [{"time": 0, "particle_size": -0.1, "mass_flow": 1}]},
            r"feed\[0\]: particle_size must be > 0",
        ),
        (
            {
                "duration": 5.0,
                "feed": [
                    {"time": 2.0, "particle_size": 0.03, "mass_flow": 1.0},
                    {"time": 1.0, "particle_size": 0.03, "mass_flow": 1.0},
                ],
            },
            "in time order",
        ),
        (
            {"duration": 5.0, "events": [{"kind": "earthquake", "start": 1, "duration": 1}]},
            r"events\[0\]: kind 'earthquake' is not one of lump, surge",
        ),
        (
            {"duration": 5.0, "events": [{"kind": "lump", "start": 1, "duration": 1}]},
            r"events\[0\]: missing \['force'\]",
        ),
        (
            {
                "duration": 5.0,
                "events": [{"kind": "dropout", "start": 1, "duration": 1, "factor": 2}],
            },
            r"events\[0\]: unknown key\(s\) \['factor'\]",
        ),
        (
            {
                "duration": 5.0,
                "events": [{"kind": "nan_burst", "start": 1, "duration": 1, "gauges": [-1]}],
            },
            "gauges must be a list of indices",
        ),
        (
            {
                "duration": 5.0,
                "events": [{"kind": "surge", "start": 1, "duration": 1, "factor": "x"}],
            },
            "factor must be a finite number",
        ),
    ],
)
def test_a_wrong_entry_is_named(document: object, message: str) -> None:
    with pytest.raises(ScenarioError, match=message):
        scenario_from_mapping(document)


def test_a_missing_file_is_a_scenario_error_naming_the_path(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"nowhere\.yaml"):
        load_scenario(tmp_path / "nowhere.yaml")
