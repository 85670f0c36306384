"""The code's topic table is msg_schemas/topics.yaml's, name, type and QoS profile."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from pipe_conveyor_monitor.core.topics import SUITE_TOPICS

pytestmark = pytest.mark.unit

CONTRACT = yaml.safe_load(
    (Path(__file__).parents[2] / "msg_schemas" / "topics.yaml").read_text(encoding="utf-8")
)


def test_the_table_is_the_contracts_topics_in_its_order() -> None:
    assert [(t.name, t.type_name, t.qos) for t in SUITE_TOPICS] == [
        (t["name"], t["type"], t["qos"]) for t in CONTRACT["topics"]
    ]
