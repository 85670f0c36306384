"""Properties of the overload detector under arbitrary input: it never raises, never makes a
negative or non-finite duration or peak, and bad inputs mixed into a valid stream change
nothing it decides.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipe_conveyor_monitor.detection.input_screen import STEP_READINGS, ScreenLimits
from pipe_conveyor_monitor.detection.overload import (
    DetectionLimits,
    Incident,
    OverloadDetector,
    Transition,
)

pytestmark = pytest.mark.unit

T0 = 1_797_000_000.0
GAUGES = ("gauge_0", "gauge_1")
SCREEN = ScreenLimits(gauges=GAUGES, stamp_tolerance=2.0)
LIMITS = DetectionLimits(absolute_limit=150.0, debounce=0.2, stale_timeout=1.0)
LATENCY_S = 0.01  # valid measurements are stamped this long before they arrive

Event = tuple[str, tuple[Any, ...]]
"""A detector method's name and its arguments."""


def run(
    events: list[Event], screen: ScreenLimits = SCREEN
) -> tuple[OverloadDetector, list[Transition]]:
    watch = OverloadDetector(LIMITS, start_time=T0, screen=screen)
    transitions: list[Transition] = []
    for method, arguments in events:
        transitions += getattr(watch, method)(*arguments).transitions
    return watch, transitions


def sound(incident: Incident) -> bool:
    """Finite start and peak; an end, if any, finite and not before the start."""
    finite = math.isfinite(incident.start) and math.isfinite(incident.peak)
    return finite and (incident.end is None or incident.start <= incident.end < math.inf)


def decided(watch: OverloadDetector, transitions: list[Transition]) -> tuple[Any, ...]:
    """Everything detection decided, comparable between runs."""
    return (
        [dataclasses.astuple(i) for i in watch.incidents],
        [(t.time, t.opened, t.cause, dataclasses.astuple(t.incident)) for t in transitions],
    )


any_float = st.floats(allow_nan=True, allow_infinity=True)
clock = st.floats(min_value=0.0, max_value=1e10)
any_event = st.one_of(
    st.tuples(
        st.just("measure"),
        st.tuples(st.sampled_from([*GAUGES, "gauge_99", ""]), any_float, any_float, clock),
    ),
    st.tuples(
        st.sampled_from(["predict", "fill_ratio", "particle_size"]), st.tuples(any_float, clock)
    ),
    st.tuples(st.just("tick"), st.tuples(clock)),
)


@settings(max_examples=300, deadline=None)
@given(events=st.lists(any_event, max_size=60), learn=st.booleans())
def test_any_input_sequence_leaves_only_sound_incidents(events: list[Event], learn: bool) -> None:
    screen = ScreenLimits(gauges=() if learn else GAUGES, stamp_tolerance=2.0, forget_after=5.0)
    watch, transitions = run(events, screen)
    assert all(sound(i) for i in watch.incidents)
    assert all(sound(t.incident) and math.isfinite(t.time) for t in transitions)


@st.composite
def valid_stream(draw: st.DrawFn) -> list[Event]:
    """Inputs of the supervised gauges as a healthy suite sends them, in arrival order."""
    events: list[Event] = []
    t = T0
    for _ in range(draw(st.integers(min_value=1, max_value=80))):
        t += draw(st.floats(min_value=0.001, max_value=0.4))
        kind = draw(st.sampled_from(["measure", "measure", "predict", "fill_ratio", "tick"]))
        if kind == "measure":
            force = draw(st.floats(min_value=0.0, max_value=300.0))
            events.append(("measure", (draw(st.sampled_from(GAUGES)), force, t - LATENCY_S, t)))
        elif kind == "predict":
            events.append(("predict", (draw(st.floats(min_value=1.0, max_value=100.0)), t)))
        elif kind == "fill_ratio":
            events.append(("fill_ratio", (draw(st.floats(min_value=0.0, max_value=2.0)), t)))
        else:
            events.append(("tick", (t,)))
    return events


def bad_input(
    draw: st.DrawFn, arrival: float, last_stamp: dict[str, float], older: dict[str, int]
) -> Event:
    """One input the screen must refuse, arriving at ``arrival`` (s). ``older`` counts, per
    gauge, the stamps before its last one slipped in since its last valid reading: fewer
    than STEP_READINGS in a row, for that many on an earlier base are a step of the
    source's clock, which the screen follows by design.
    """
    gauge = draw(st.sampled_from(GAUGES))
    kinds = ["nan", "inf", "zero", "ahead", "behind", "frame", "prediction", "feed"]
    may_be_older = gauge in last_stamp and older.get(gauge, 0) < STEP_READINGS - 1
    kind = draw(st.sampled_from([*kinds, "older"] if may_be_older else kinds))
    if kind == "older":
        older[gauge] = older.get(gauge, 0) + 1
    far = draw(st.floats(min_value=2.001, max_value=1e9))
    stamp = {
        "ahead": arrival + far,
        "behind": arrival - far,
        "zero": 0.0,
        "older": last_stamp.get(gauge, 0.0) - draw(st.floats(min_value=0.0, max_value=1.0)),
    }.get(kind, arrival - LATENCY_S)
    force = {"nan": math.nan, "inf": draw(st.sampled_from([math.inf, -math.inf]))}.get(kind, 500.0)
    if kind == "frame":
        return (
            "measure",
            (draw(st.sampled_from(["gauge_99", "", "GAUGE_0"])), 500.0, stamp, arrival),
        )
    if kind in ("prediction", "feed"):
        method = (
            "predict"
            if kind == "prediction"
            else draw(st.sampled_from(["fill_ratio", "particle_size"]))
        )
        value = draw(st.sampled_from([math.nan, math.inf, -math.inf, -1.0]))
        return (method, (value, arrival))
    return ("measure", (gauge, force, stamp, arrival))


@st.composite
def mixed(draw: st.DrawFn) -> tuple[list[Event], list[Event]]:
    """A valid stream, and the same stream with bad inputs slipped in between."""
    valid = draw(valid_stream())
    with_bad: list[Event] = []
    last_stamp: dict[str, float] = {}
    older: dict[str, int] = {}
    arrival = T0
    for event in valid:
        for _ in range(draw(st.integers(min_value=0, max_value=2))):
            with_bad.append(bad_input(draw, arrival, last_stamp, older))
        with_bad.append(event)
        method, arguments = event
        arrival = arguments[-1]
        if method == "measure":
            last_stamp[arguments[0]] = arguments[2]
            older[arguments[0]] = 0
    return valid, with_bad


@settings(max_examples=300, deadline=None)
@given(streams=mixed())
def test_bad_inputs_mixed_into_a_valid_stream_change_nothing_detection_decides(
    streams: tuple[list[Event], list[Event]],
) -> None:
    valid, with_bad = streams
    clean, clean_transitions = run(valid)
    dirty, dirty_transitions = run(with_bad)
    assert clean.screen.refusals == {}
    assert decided(dirty, dirty_transitions) == decided(clean, clean_transitions)
    refused = sum(entry.count for entry in dirty.screen.refusals.values())
    # a stamp back is held until its gauge's next reading shows it out of order
    assert refused + dirty.screen.pending == len(with_bad) - len(valid)
