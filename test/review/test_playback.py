"""What a replay plays and when: the recorded publishers' QoS, the topics chosen and
renamed, each message's due time.
"""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.playback import Pace, RecordedQos, TopicChoice, recorded_qos

pytestmark = pytest.mark.unit

RELIABLE_LATCHED = (
    "- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: transient_local\n"
)
BEST_EFFORT = (
    "- history: keep_last\n  depth: 50\n  reliability: best_effort\n  durability: volatile\n"
)


def test_a_replay_offers_what_every_recorded_publisher_offered() -> None:
    assert recorded_qos(RELIABLE_LATCHED) == RecordedQos("reliable", "transient_local", 10)
    assert recorded_qos(RELIABLE_LATCHED + BEST_EFFORT) == RecordedQos(
        "best_effort", "volatile", 50
    )


@pytest.mark.parametrize(
    "text", ["", "not: [yaml", "42", "- 1\n- 2\n", "- {depth: deep, reliability: reliable}\n"]
)
def test_unreadable_qos_metadata_falls_back_to_the_defaults(text: str) -> None:
    assert recorded_qos(text).durability == "volatile"
    assert recorded_qos(text).depth == 10


def test_logs_and_graph_traffic_play_only_when_named() -> None:
    default = TopicChoice.of([], [], [])
    assert default.plays("/belt/lateral_force")
    assert not default.plays("/rosout")
    assert not default.plays("/clock")
    assert TopicChoice.of(["/rosout"], [], []).plays("/rosout")
    assert not TopicChoice.of([], ["/supervisor/overload"], []).plays("/supervisor/overload")


def test_a_remap_renames_and_a_malformed_one_is_refused() -> None:
    choice = TopicChoice.of([], [], ["/belt/lateral_force:=/replayed/force"])
    assert choice.name("/belt/lateral_force") == "/replayed/force"
    assert choice.name("/model/lateral_force") == "/model/lateral_force"
    with pytest.raises(ReviewError, match="expected OLD:=NEW"):
        TopicChoice.of([], [], ["/belt/lateral_force=/x"])


def test_messages_are_due_at_the_recorded_pace_times_the_rate() -> None:
    pace = Pace(origin_ns=1_000_000_000, started_ns=50, rate=2.0)
    assert pace.due_ns(1_000_000_000) == 50
    assert pace.due_ns(3_000_000_000) == 50 + 1_000_000_000
