"""A site's conveyors rolled up from their nodes' statuses: the aggregator's rule per
conveyor and over the site, STALE when a conveyor falls silent, and an ERROR never hidden.
"""

from __future__ import annotations

import pytest

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.detection.site_state import GaugeView, SiteState, conveyor_of

pytestmark = pytest.mark.unit

T0 = 1_797_000_000.0


def report(level: Level, message: str = "", **values: str) -> HealthReport:
    return HealthReport(level=level, message=message, values=values)


def test_a_status_belongs_to_the_namespace_of_the_node_that_published_it() -> None:
    assert conveyor_of("/conveyor_1/supervisor: overload") == "/conveyor_1"
    assert conveyor_of("/site/a/strain_sensor: gauge gauge_0") == "/site/a"
    assert conveyor_of("/supervisor: overload") is None  # a node at the root: no conveyor
    assert conveyor_of("overload") is None
    assert conveyor_of("supervisor: overload") is None


def test_each_conveyor_rolls_up_its_own_statuses_and_the_site_rolls_up_the_conveyors() -> None:
    site = SiteState(stale_after_s=3.0)
    site.take(
        "/conveyor_1/supervisor: overload",
        report(
            Level.ERROR,
            "absolute_limit on gauge_0",
            open_incidents="1",
            incidents="4",
            predicted_force_n="45.4",
        ),
        T0,
    )
    site.take("/conveyor_1/strain_sensor: gauge gauge_0", report(Level.OK), T0)
    site.take("/conveyor_2/supervisor: overload", report(Level.OK, "no overload"), T0)
    site.take("/conveyor_2/strain_sensor: gauge gauge_0", report(Level.WARN, "not tared"), T0)
    one, two = site.views(T0 + 1.0)
    assert (one.name, one.level, one.open_incidents, one.incident_count) == (
        "/conveyor_1",
        Level.ERROR,
        1,
        4,
    )
    assert one.predicted_force_n == 45.4
    assert one.message == "/conveyor_1/supervisor: overload: absolute_limit on gauge_0"
    assert (two.level, two.message) == (
        Level.WARN,
        "/conveyor_2/strain_sensor: gauge gauge_0: not tared",
    )
    assert site.site_level(T0 + 1.0) is Level.ERROR


def test_a_silent_conveyor_goes_stale_and_one_last_heard_in_error_stays_in_error() -> None:
    site = SiteState(stale_after_s=3.0)
    site.take(
        "/conveyor_1/supervisor: overload", report(Level.ERROR, "absolute_limit on gauge_0"), T0
    )
    site.take("/conveyor_2/supervisor: overload", report(Level.OK, "no overload"), T0)
    site.take("/conveyor_3/supervisor: overload", report(Level.OK, "no overload"), T0)
    site.take("/conveyor_3/supervisor: overload", report(Level.OK, "no overload"), T0 + 4.0)
    one, two, three = site.views(T0 + 4.0)
    assert one.level is Level.ERROR
    assert one.message.startswith("silent for 4.0 s; last heard in ERROR: ")
    assert (two.level, two.message) == (Level.STALE, "silent for 4.0 s; last heard in OK")
    assert three.level is Level.OK
    assert site.site_level(T0 + 4.0) is Level.ERROR


def test_a_conveyor_whose_supervisor_is_unheard_while_its_other_nodes_talk_is_never_ok() -> None:
    site = SiteState(stale_after_s=3.0)
    site.take("/conveyor_1/strain_sensor: gauge gauge_0", report(Level.OK), T0)
    (unheard,) = site.views(T0)
    assert (unheard.level, unheard.message) == (
        Level.STALE,
        "its supervisor never heard: nothing judges its overloads",
    )
    assert unheard.gauges["gauge_0"].level is Level.STALE
    site.take("/conveyor_1/supervisor: overload", report(Level.OK, "no overload"), T0)
    assert site.views(T0)[0].level is Level.OK
    for later in (2.0, 4.0):  # the strain sensor talks on, the supervisor has stopped
        site.take("/conveyor_1/strain_sensor: gauge gauge_0", report(Level.OK), T0 + later)
    (silent,) = site.views(T0 + 4.0)
    assert (silent.level, silent.message) == (
        Level.STALE,
        "its supervisor silent for 4.0 s: nothing judges its overloads",
    )
    site.take(
        "/conveyor_1/strain_sensor: gauge gauge_0", report(Level.ERROR, "saturated"), T0 + 4.0
    )
    (failing,) = site.views(T0 + 4.0)
    assert failing.level is Level.ERROR  # never shown milder for its silent supervisor
    assert failing.message.startswith("its supervisor silent for 4.0 s")


def test_a_conveyor_that_comes_back_is_live_again() -> None:
    site = SiteState(stale_after_s=3.0)
    site.take("/conveyor_1/supervisor: overload", report(Level.OK), T0)
    assert site.views(T0 + 10.0)[0].level is Level.STALE
    site.take("/conveyor_1/supervisor: overload", report(Level.OK), T0 + 10.0)
    (back,) = site.views(T0 + 10.5)
    assert (back.level, back.heartbeat) == (Level.OK, 2)


def test_an_expected_conveyor_never_heard_is_stale_and_no_conveyor_at_all_is_a_stale_site() -> None:
    assert SiteState(stale_after_s=3.0).site_level(T0) is Level.STALE
    site = SiteState(stale_after_s=3.0, expected=("/conveyor_9",))
    (view,) = site.views(T0)
    assert (view.level, view.message, view.last_heard_s) == (Level.STALE, "never heard", None)
    site.take("/conveyor_1/supervisor: overload", report(Level.OK), T0)
    assert site.site_level(T0) is Level.WARN  # one live, one stale: at least WARN


def test_values_that_are_no_numbers_are_none_never_made_up() -> None:
    site = SiteState(stale_after_s=3.0)
    site.take(
        "/c/supervisor: overload",
        report(Level.OK, open_incidents="-1", incidents="x", predicted_force_n="nan"),
        T0,
    )
    (view,) = site.views(T0)
    assert (view.open_incidents, view.incident_count, view.predicted_force_n) == (None, None, None)


def test_a_conveyors_overload_events_are_counted_with_the_newest_kept() -> None:
    site = SiteState(stale_after_s=3.0, expected=("/conveyor_1",))
    site.take_event("/conveyor_1", "opened: absolute_limit on gauge_0")
    site.take_event("/conveyor_1", "cleared after 0.31 s")
    site.take_event("/conveyor_9", "not of this site")  # no such conveyor: not kept
    (view,) = site.views(T0)
    assert (view.events, view.last_event) == (2, "cleared after 0.31 s")


def test_a_gauge_shows_its_force_and_is_never_shown_better_than_its_rules_say() -> None:
    site = SiteState(stale_after_s=3.0)
    overload = {
        "measured_force_n.gauge_0": "212.5",
        "level.gauge_0": "ERROR",
        "measured_force_n.gauge_1": "none",
        "level.gauge_1": "OK",
    }
    site.take("/conveyor_1/supervisor: overload", report(Level.ERROR, **overload), T0)
    site.take("/conveyor_1/strain_sensor: gauge gauge_0", report(Level.OK), T0)
    site.take(
        "/conveyor_1/strain_sensor: gauge gauge_1", report(Level.WARN, latest_force_n="40.5"), T0
    )
    not_a_number = report(Level.OK, latest_force_n="nan")
    site.take("/conveyor_1/strain_sensor: gauge gauge_2", not_a_number, T0)
    (view,) = site.views(T0 + 1.0)
    assert view.gauges["gauge_0"] == GaugeView(force_n=212.5, level=Level.ERROR)
    # no force from detection yet: the sensor's latest, at the sensor's level
    assert view.gauges["gauge_1"] == GaugeView(force_n=40.5, level=Level.WARN)
    # a force that is not a number is no force
    assert view.gauges["gauge_2"] == GaugeView(force_n=None, level=Level.OK)
    (silent,) = site.views(T0 + 10.0)
    assert {gauge: g.level for gauge, g in silent.gauges.items()} == {
        "gauge_0": Level.ERROR,
        "gauge_1": Level.STALE,
        "gauge_2": Level.STALE,
    }
