"""The shipped strain_sensor parameter files are complete, consistent settings."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from pipe_conveyor_monitor.nodes.strain_sensor_parameters import (
    STRAIN_SENSOR_PARAMETERS,
    calibration_from,
    chain_settings_from,
    modbus_settings_from,
)

CONFIG = Path(__file__).parents[2] / "config"


def flattened(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """ROS parameter names of a nested ros__parameters mapping (``modbus: {host: ..}``)."""
    names: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            names |= flattened(value, f"{prefix}{key}.")
        else:
            names[f"{prefix}{key}"] = value
    return names


def node_values(file_name: str) -> dict[str, Any]:
    document = yaml.safe_load((CONFIG / file_name).read_text(encoding="utf-8"))
    given = flattened(document["/**/strain_sensor"]["ros__parameters"])
    unknown = set(given) - set(STRAIN_SENSOR_PARAMETERS)
    assert not unknown, f"{file_name} sets parameters the node does not have: {unknown}"
    defaults = {name: p.default for name, p in STRAIN_SENSOR_PARAMETERS.items()}
    return defaults | given


@pytest.mark.parametrize("file_name", ["strain_sensor.yaml", "strain_sensor_six_gauges.yaml"])
def test_each_file_makes_a_valid_chain_and_calibration(file_name: str) -> None:
    values = node_values(file_name)
    settings = chain_settings_from(values, float(values["sample_rate"]))
    assert settings.low_pass.cutoff_hz == 20.0
    assert len(calibration_from(values).gains) == len(values["gauges"])


def test_the_defaults_file_repeats_the_declared_defaults() -> None:
    values = node_values("strain_sensor.yaml")
    differing = {
        name
        for name, parameter in STRAIN_SENSOR_PARAMETERS.items()
        if values[name] != parameter.default and name != "hardware_id"
    }
    assert not differing


def test_the_six_gauge_station_reads_one_float_per_gauge_in_one_request() -> None:
    settings = modbus_settings_from(node_values("strain_sensor_six_gauges.yaml"))
    assert len(settings.registers.addresses) == 6
    assert (settings.registers.start, settings.registers.count) == (0, 12)
