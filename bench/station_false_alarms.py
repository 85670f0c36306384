"""A station's rules on normal running, for far longer than a test can wait: the false
alarms that hours of a sound station raise, and the rate per 1000 h they bound.

    PYTHONPATH=test:bench .venv/bin/python bench/station_false_alarms.py [--hours 50]
        [--smoke] [--json FILE]

The six-roller station of the station rules' tests (test/station_ring.py: the ring's
physics, forming forces tared away, 0.2 N of noise on every reading at 5 Hz) on a load
stepping through 30, 45 and 60 N a roller every 10 minutes, judged by the supervisor's
station monitor and detection with every station rule on, the learned band among them (one
band, learned on half an hour of another seed). Runs of 2 h, each on a seed of its own,
add up to ``--hours``. Figures: the hours judged, the station incidents they raised
(target 0) and the rate those bound: the one-sided 95 % upper limit of a Poisson rate with
that count over that time, chi2_{0.95, 2 (k + 1)} / 2 / T, per 1000 h (3.0 / T for none).
"""

from __future__ import annotations

import argparse
import time

from common import Result, arguments, report
from scipy import stats
from station_ring import judge, learned_band, stepped_material

RUN_S = 7200.0
SMOKE_RUN_S = 600.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--hours", type=float, default=50.0, help="hours of normal running")
    options = arguments(__doc__, parser)
    run_s = SMOKE_RUN_S if options.smoke else RUN_S
    runs = 1 if options.smoke else max(1, round(options.hours * 3600.0 / run_s))
    band = learned_band()
    start = time.perf_counter()
    incidents = []
    for seed in range(100, 100 + runs):
        incidents += judge(run_s, material=stepped_material, band=band, seed=seed).incidents
    wall = time.perf_counter() - start
    hours = runs * run_s / 3600.0
    bound = stats.chi2.ppf(0.95, 2 * (len(incidents) + 1)) / 2.0 / hours * 1000.0
    names = sorted({f"{i.rule.value} on {i.subject}" for i in incidents})
    rows = [
        Result(
            benchmark="station_false_alarms",
            figure="normal running judged",
            value=hours,
            unit="h",
            note=f"{runs} runs of {run_s / 3600.0:g} h in {wall:.0f} s",
        ),
        Result(
            benchmark="station_false_alarms",
            figure="station incidents raised by it",
            value=len(incidents),
            unit="",
            target="0",
            met=not incidents,
            note=", ".join(names),
        ),
        Result(
            benchmark="station_false_alarms",
            figure="false alarms, 95 % upper bound",
            value=bound,
            unit="per 1000 h",
        ),
    ]
    report(rows, options.json)


if __name__ == "__main__":
    main()
