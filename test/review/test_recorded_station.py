"""The station a recording's supervisor names, as calibrate and review read it back: the
recorded texts of its parameters, an empty name as no station, and a station or band that
cannot be one refused by name (a hand-made or damaged recording), never a traceback.
"""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.review.errors import ReviewError
from pipe_conveyor_monitor.review.recorded_station import recorded_station

pytestmark = pytest.mark.unit

GAUGES = "['a', 'b', 'c']"


def test_the_recorded_texts_make_the_station_and_an_empty_name_none() -> None:
    station = recorded_station(
        {"station.name": "s", "station.gauges": GAUGES, "station.window": "2.0"}, "x.mcap"
    )
    assert station is not None
    assert (station.name, station.gauges, station.window) == ("s", ("a", "b", "c"), 2.0)
    assert recorded_station({"station.name": "", "station.gauges": "['']"}, "x.mcap") is None


@pytest.mark.parametrize(
    ("recorded", "reason"),
    [
        ({"station.gauges": "['a', 'b']"}, "at least 3 rollers make a ring"),
        ({"station.window": "'long'"}, "station.window"),
        (
            {"station.band.terms": "['constant']", "station.band.coefficients": "[1.0]"},
            "1 coefficients and 0 design numbers for 3 rollers",
        ),
        ({"station.baselines": "[1.0]"}, "1 baselines for 3 rollers"),
    ],
)
def test_a_station_or_band_that_cannot_be_is_refused_by_name(
    recorded: dict[str, str], reason: str
) -> None:
    texts = {"station.name": "s", "station.gauges": GAUGES} | recorded
    with pytest.raises(ReviewError, match=r"^x\.mcap: ") as refused:
        recorded_station(texts, "x.mcap")
    assert reason in str(refused.value)
