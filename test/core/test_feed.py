"""The feed's quantities are the topic contract's feed topics, in its units, and the units
a PLC register may be in are scaled to them.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from pipe_conveyor_monitor.acquisition.sources.plant_feed import UNITS
from pipe_conveyor_monitor.core.feed import FeedQuantity

pytestmark = pytest.mark.unit

CONTRACT = yaml.safe_load(
    (Path(__file__).parents[2] / "msg_schemas" / "topics.yaml").read_text(encoding="utf-8")
)


@pytest.mark.parametrize("quantity", list(FeedQuantity), ids=lambda q: q.value)
def test_each_quantity_is_a_contract_topic_in_its_si_unit(quantity: FeedQuantity) -> None:
    (topic,) = [t for t in CONTRACT["topics"] if t["name"] == quantity.topic]
    assert topic["units"] == quantity.unit
    assert topic["type"] == "std_msgs/msg/Float64"
    assert UNITS[quantity][quantity.unit] == 1.0  # a register in the SI unit is not scaled
