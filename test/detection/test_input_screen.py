"""Inputs a wrong clock, a broken sensor or a foreign publisher sends: refused, counted,
reported, and without effect on detection; a live overload after them is still warned.
"""

from __future__ import annotations

import math

import pytest

from pipe_conveyor_monitor.core.levels import Level
from pipe_conveyor_monitor.detection.input_screen import (
    MAX_SUBJECTS,
    OTHER_SUBJECTS,
    Refusal,
    ScreenLimits,
)
from pipe_conveyor_monitor.detection.overload import (
    DetectionLimits,
    Judgement,
    OverloadDetector,
    Rule,
    Transition,
)

pytestmark = pytest.mark.unit

T0 = 1_797_000_000.0  # s, a ROS time of today
LIMITS = DetectionLimits(absolute_limit=150.0, prediction_tolerance=0.2, debounce=0.5)
SCREEN = ScreenLimits(gauges=("gauge_0",), stamp_tolerance=2.0, forget_after=60.0)
PREDICTED_N = 19.9
STEP_S = 0.01


def detector() -> OverloadDetector:
    watch = OverloadDetector(LIMITS, start_time=T0, screen=SCREEN)
    watch.predict(PREDICTED_N, arrival=T0)
    return watch


def live_overload(watch: OverloadDetector, start: float, seconds: float = 1.0) -> float | None:
    """40 N (2 x the prediction) on gauge_0 from ``start`` on; the stamp of the opening
    ``exceeds_prediction`` WARN, measured from ``start`` (None if none opened).
    """
    for k in range(round(seconds / STEP_S)):
        t = start + k * STEP_S
        for transition in watch.measure("gauge_0", 40.0, stamp=t, arrival=t).transitions:
            if transition.opened and transition.incident.rule is Rule.EXCEEDS_PREDICTION:
                return transition.time - start
    return None


BAD_MEASUREMENTS = {
    "stamped 10^6 s ahead": ("gauge_0", 40.0, T0 + 1.0e6, Refusal.STAMP_OFF_CLOCK),
    "stamped sec = 2^31 - 1": ("gauge_0", 40.0, float(2**31 - 1), Refusal.STAMP_OFF_CLOCK),
    "stamped 10^6 s behind": ("gauge_0", 40.0, T0 - 1.0e6, Refusal.STAMP_OFF_CLOCK),
    "stamped 0": ("gauge_0", 40.0, 0.0, Refusal.NO_STAMP),
    "a NaN force": ("gauge_0", math.nan, T0, Refusal.NOT_FINITE),
    "an infinite force": ("gauge_0", math.inf, T0, Refusal.NOT_FINITE),
    "an unknown frame": ("gauge_99", 40.0, T0, Refusal.UNKNOWN_GAUGE),
    "an empty frame": ("", 40.0, T0, Refusal.UNKNOWN_GAUGE),
}


@pytest.mark.parametrize("case", sorted(BAD_MEASUREMENTS))
def test_after_a_bad_measurement_a_live_overload_still_opens_within_the_debounce(
    case: str,
) -> None:
    gauge, force, stamp, refusal = BAD_MEASUREMENTS[case]
    watch = detector()
    assert watch.measure(gauge, force, stamp, arrival=T0 + 0.5).transitions == []
    assert watch.screen.refusals[(gauge, refusal)].count == 1
    assert watch.incidents == []
    latency = live_overload(watch, start=T0 + 1.0)
    assert latency is not None
    assert LIMITS.debounce <= latency <= LIMITS.debounce + 0.05


def test_a_zero_stamped_reading_neither_skips_the_debounce_nor_clears_an_error() -> None:
    watch = detector()
    t = T0 + 1.0
    (opened,) = [x for x in watch.measure("gauge_0", 200.0, t, t).transitions if x.opened]
    assert opened.incident.rule is Rule.ABSOLUTE_LIMIT
    assert watch.measure("gauge_0", 20.0, stamp=0.0, arrival=t + 0.1).transitions == []
    assert [i.rule for i in watch.open_incidents()] == [Rule.ABSOLUTE_LIMIT]
    assert watch.level() is Level.ERROR


def test_a_repeated_stamp_or_one_out_of_order_is_refused() -> None:
    watch = detector()
    watch.measure("gauge_0", 10.0, stamp=T0 + 1.0, arrival=T0 + 1.0)
    assert watch.measure("gauge_0", 200.0, stamp=T0 + 1.0, arrival=T0 + 1.01).transitions == []
    # one stamped back, then the stamps go on where they were: it was out of order
    assert watch.measure("gauge_0", 200.0, stamp=T0 + 0.9, arrival=T0 + 1.02).transitions == []
    assert watch.measure("gauge_0", 10.0, stamp=T0 + 1.03, arrival=T0 + 1.03).transitions == []
    assert watch.screen.refusals[("gauge_0", Refusal.STAMP_NOT_LATER)].count == 2
    assert watch.screen.clock_steps == {}
    assert watch.incidents == []


def test_a_step_back_of_the_sources_clock_is_a_new_time_base_and_an_overload_still_opens() -> None:
    """An NTP correction on the DAQ steps its stamps back 1.5 s (inside the tolerance); a
    300 N overload follows at once: ERROR at its first reading, nothing refused.
    """
    watch = detector()
    for k in range(50):
        t = T0 + 1.0 + 0.01 * k
        watch.measure("gauge_0", 20.0, stamp=t, arrival=t)
    stepped: list[Transition] = []
    for k in range(130):  # 1.3 s of overload on the new base
        arrival = T0 + 1.5 + 0.01 * k
        stepped += watch.measure("gauge_0", 300.0, stamp=arrival - 1.5, arrival=arrival).transitions
    opened = {t.incident.rule: t for t in stepped if t.opened}
    assert opened[Rule.ABSOLUTE_LIMIT].time == pytest.approx(T0)  # the first on the new base
    assert opened[Rule.EXCEEDS_PREDICTION].time == pytest.approx(T0 + LIMITS.debounce)
    assert watch.screen.refusals == {}
    assert watch.screen.clock_steps["gauge_0"].count == 1
    report = watch.screen.report(T0 + 3.0, hold=10.0)
    assert report.level is Level.WARN
    assert report.message == (
        "clock steps: gauge_0: its clock stepped back 1.490 s: stamps taken from the new "
        "base (1 so far)"
    )
    assert report.values["clock_steps.gauge_0"] == "1"


def test_an_open_overload_across_a_step_ends_and_opens_again_on_the_new_base() -> None:
    watch = detector()
    for k in range(30):  # 200 N: relative and absolute rules open
        t = T0 + 1.0 + 0.05 * k
        watch.measure("gauge_0", 200.0, stamp=t, arrival=t)
    assert {i.rule for i in watch.open_incidents()} == {
        Rule.ABSOLUTE_LIMIT,
        Rule.EXCEEDS_PREDICTION,
    }
    transitions: list[Transition] = []
    for k in range(30):  # still 200 N, stamped 1.5 s back
        arrival = T0 + 2.5 + 0.05 * k
        transitions += watch.measure(
            "gauge_0", 200.0, stamp=arrival - 1.5, arrival=arrival
        ).transitions
    ended = [t for t in transitions if not t.opened]
    assert {t.cause for t in ended} == {"gauge_0's clock went back 1.450 s"}
    reopened = {t.incident.rule: t for t in transitions if t.opened}
    assert reopened[Rule.ABSOLUTE_LIMIT].time == pytest.approx(T0 + 1.0)  # at once
    # the relative rule after its debounce on the new base, not the old one's
    assert reopened[Rule.EXCEEDS_PREDICTION].time == pytest.approx(T0 + 1.5)


def test_a_refused_measurement_does_not_refresh_staleness() -> None:
    watch = detector()
    stale = watch.tick(T0 + 2.5).transitions
    assert (Rule.STALE_MEASUREMENT, "gauge_0") in {
        (t.incident.rule, t.incident.subject) for t in stale
    }
    assert watch.measure("gauge_0", math.nan, stamp=T0 + 2.6, arrival=T0 + 2.6).transitions == []
    assert Rule.STALE_MEASUREMENT in {i.rule for i in watch.open_incidents()}


def test_an_absurd_but_finite_force_is_an_error_shown_in_bounded_width() -> None:
    watch = detector()
    (opened,) = [
        x for x in watch.measure("gauge_0", 1.0e308, T0 + 1, T0 + 1).transitions if x.opened
    ]
    assert opened.incident.rule is Rule.ABSOLUTE_LIMIT
    assert opened.incident.describe() == (
        "absolute_limit on gauge_0: measured 1.000e+308 N above the limit 150 N"
    )


def test_non_finite_or_negative_feed_values_and_predictions_are_refused() -> None:
    watch = detector()
    t = T0 + 1.0
    assert watch.particle_size(math.nan, arrival=t).transitions == []
    assert watch.particle_size(0.0, arrival=t).transitions == []
    assert watch.fill_ratio(math.inf, arrival=t).transitions == []
    assert watch.fill_ratio(-1.0, arrival=t).transitions == []
    assert watch.predict(math.inf, arrival=t).transitions == []
    assert watch.incidents == []
    assert set(watch.screen.refusals) == {
        ("particle_size", Refusal.NOT_FINITE),
        ("particle_size", Refusal.NOT_POSITIVE),
        ("fill_ratio", Refusal.NOT_FINITE),
        ("fill_ratio", Refusal.NEGATIVE),
        ("prediction", Refusal.NOT_FINITE),
    }
    # the prediction before the infinite one still holds
    assert live_overload(watch, start=T0 + 1.0) == pytest.approx(LIMITS.debounce)


def test_an_unknown_frame_is_reported_once_and_never_goes_stale() -> None:
    watch = detector()
    notices = [
        notice
        for k in range(5)
        for notice in watch.measure("gauge_99", 40.0, stamp=T0 + k, arrival=T0 + k).notices
    ]
    assert len([n for n in notices if "gauge_99" in n]) == 1
    subjects = {t.incident.subject for t in watch.tick(T0 + 24.0).transitions}
    assert "gauge_99" not in subjects
    assert "gauge_99" not in {i.subject for i in watch.open_incidents()}
    assert watch.screen.refusals[("gauge_99", Refusal.UNKNOWN_GAUGE)].count == 5


def test_the_refusal_report_warns_naming_the_gauge_and_offset_then_clears() -> None:
    watch = detector()
    watch.measure("gauge_0", 40.0, stamp=T0 + 1.0e6, arrival=T0)
    report = watch.screen.report(T0 + 5.0, hold=10.0)
    assert report.level is Level.WARN
    assert report.message == (
        "refused inputs: gauge_0: stamp 1.000e+06 s ahead of the clock (tolerance 2 s) (1 so far)"
    )
    assert report.values == {"refused.gauge_0.stamp_off_clock": "1"}
    assert watch.screen.report(T0 + 10.5, hold=10.0).level is Level.OK


def test_a_publisher_inventing_frames_cannot_grow_the_counts_without_bound() -> None:
    watch = detector()
    for k in range(10 * MAX_SUBJECTS):
        watch.measure(f"bogus_{k}" + "x" * 1000, 1.0, stamp=T0, arrival=T0)
    subjects = {subject for subject, _ in watch.screen.refusals}
    assert len(subjects) == MAX_SUBJECTS
    assert OTHER_SUBJECTS in subjects
    assert max(len(s) for s in subjects) <= 64


def test_the_clock_going_back_ends_open_incidents_and_starts_afresh() -> None:
    watch = detector()
    t = T0 + 1.0
    watch.measure("gauge_0", 200.0, stamp=t, arrival=t)
    watch.measure("gauge_0", 210.0, stamp=t + 0.1, arrival=t + 0.1)
    back = T0 - 3600.0  # a playback restarting an hour earlier
    restart = watch.tick(back)
    (closed,) = [x for x in restart.transitions if x.incident.rule is Rule.ABSOLUTE_LIMIT]
    assert not closed.opened
    assert closed.cause.startswith("the clock went back 3601.100 s")
    assert closed.incident.end == pytest.approx(t + 0.1)  # its latest input, not the jump
    assert watch.open_incidents() == []
    assert restart.notices == ["the clock went back 3601.100 s: detection starts afresh"]
    # on the new time base the same gauge is supervised from scratch
    (opened,) = [
        x for x in watch.measure("gauge_0", 200.0, back + 0.1, back + 0.1).transitions if x.opened
    ]
    assert opened.incident.start == pytest.approx(back + 0.1)


def ticks(watch: OverloadDetector, start: float, end: float) -> Judgement:
    """Ticks every second from ``start`` to ``end`` (s), as the supervisor's timer does:
    what they did, together.
    """
    transitions: list[Transition] = []
    notices: list[str] = []
    t = start
    while t <= end + 1e-9:
        judged = watch.tick(t)
        transitions += judged.transitions
        notices += judged.notices
        t += 1.0
    return Judgement(True, transitions, notices)


def test_a_small_step_back_of_the_clock_is_taken_at_the_latest_time() -> None:
    watch = detector()
    ticks(watch, T0 + 1.0, T0 + 10.0)
    late = watch.measure("gauge_0", 10.0, stamp=T0 + 9.5, arrival=T0 + 9.5)  # 0.5 s late
    assert late.used
    assert late.notices == []  # no restart
    assert watch.screen.refusals == {}


def test_a_learnt_gauge_that_stops_is_let_go_with_its_incidents() -> None:
    watch = OverloadDetector(
        LIMITS, start_time=T0, screen=ScreenLimits(gauges=(), forget_after=60.0)
    )
    watch.measure("roller_1", 10.0, stamp=T0 + 1.0, arrival=T0 + 1.0)
    stale = watch.tick(T0 + 5.0).transitions
    assert (Rule.STALE_MEASUREMENT, "roller_1") in {
        (t.incident.rule, t.incident.subject) for t in stale
    }
    let_go = ticks(watch, T0 + 6.0, T0 + 62.0)
    (ended,) = [t for t in let_go.transitions if t.incident.subject == "roller_1"]
    assert ended.cause == "roller_1 let go after 60 s of silence"
    assert watch.screen.supervised() == ()
    assert let_go.notices == ["roller_1 let go: silent for more than 60 s"]
    # with no gauge left the measurement as a whole goes stale again, counted from then
    assert watch.tick(T0 + 63.0).transitions == []
    assert {t.incident.subject for t in watch.tick(T0 + 64.5).transitions} == {"measurement"}


def test_a_clock_jumping_ahead_raises_no_staleness_and_starts_afresh() -> None:
    """A replay started after another, hours later: the jump itself is no incident."""
    watch = detector()
    watch.measure("gauge_0", 200.0, stamp=T0 + 1.0, arrival=T0 + 1.0)
    ended = watch.tick(T0 + 7200.0).transitions
    assert [(t.opened, t.incident.rule) for t in ended] == [(False, Rule.ABSOLUTE_LIMIT)]
    assert ended[0].cause == "the clock jumped ahead 7199.000 s"
    assert (
        watch.tick(T0 + 7201.0).transitions == []
    )  # nothing is stale: the references started again
    assert watch.open_incidents() == []


def test_a_clock_that_has_not_started_starts_at_its_first_time() -> None:
    """use_sim_time before the first /clock: ROS time 0, then the recording's time."""
    watch = OverloadDetector(LIMITS, start_time=0.0, screen=SCREEN)
    assert watch.tick(T0).transitions == []
    assert watch.predict(PREDICTED_N, arrival=T0 + 0.5).transitions == []
    assert watch.tick(T0 + 1.0).transitions == []  # no stale_prediction "for 1.8e9 s"


def test_an_incident_from_a_saturated_gauge_says_so() -> None:
    watch = detector()
    watch.mark_saturated("gauge_0", True)
    (opened,) = [x for x in watch.measure("gauge_0", 432.5, T0 + 1, T0 + 1).transitions if x.opened]
    assert opened.incident.saturated
    assert opened.incident.describe().endswith(
        "above the limit 150 N (saturated: the converter read its full scale)"
    )
    watch.mark_saturated("gauge_0", False)
    assert not [x for x in watch.measure("gauge_0", 10.0, T0 + 2, T0 + 2).transitions if x.opened]


def test_measurements_handled_late_are_screened_on_their_arrival_and_restart_nothing() -> None:
    """A backlog (the supervisor busy for 4 s): each measurement's stamp is checked
    against when it arrived, detection's clock is when it is handled; nothing restarts,
    nothing is refused, and the overload in the backlog opens on its stamps.
    """
    watch = detector()
    ticks(watch, T0 + 1.0, T0 + 14.0)  # the timer ran on while the messages queued
    handled = T0 + 14.5
    opened: list[Transition] = []
    notices: list[str] = []
    for k in range(100):  # received 10.0 .. 11.0 s, handled at 14.5 s
        arrival = T0 + 10.0 + 0.01 * k
        force = 300.0 if k >= 50 else 20.0
        judged = watch.measure("gauge_0", force, arrival - 0.005, arrival, now=handled)
        opened += judged.transitions
        notices += judged.notices
    assert watch.screen.refusals == {}
    assert notices == []  # nothing restarted
    (error,) = [t for t in opened if t.opened and t.incident.rule is Rule.ABSOLUTE_LIMIT]
    assert error.time == pytest.approx(T0 + 10.5 - 0.005)


def test_each_input_says_whether_detection_used_it_and_what_it_has_for_the_log() -> None:
    watch = detector()
    used = watch.measure("gauge_0", 40.0, stamp=T0 + 1.0, arrival=T0 + 1.0)
    refused = watch.measure("gauge_0", math.nan, stamp=T0 + 1.1, arrival=T0 + 1.1)
    again = watch.measure("gauge_0", math.nan, stamp=T0 + 1.2, arrival=T0 + 1.2)
    undecodable = watch.malformed("belt/lateral_force", T0 + 1.3, "3 bytes: truncated CDR")
    assert (used.used, used.notices) == (True, [])
    assert (refused.used, refused.transitions) == (False, [])
    assert len(refused.notices) == 1
    assert refused.notices[0].startswith("refused gauge_0: ")
    assert (again.used, again.notices) == (False, [])  # further ones are counted, not logged
    assert undecodable.used is False
    assert len(undecodable.notices) == 1
