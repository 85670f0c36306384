"""The virtual rig's DEM speed: particle-steps per second of LAMMPS on this machine, on one
and on all cores, for a bed of 12,000 spheres of 10 mm (the study's sphere count) at the
softened stiffness; and the study sweep's wall time estimated from that speed.

    PYTHONPATH=test:bench .venv/bin/python bench/virtual_rig.py [--smoke] [--json FILE]

The measured sweep itself (``virtual_rig config/virtual_rig/study_rig.yaml``, about 45
minutes here) is in the README; this benchmark takes about a minute.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

from common import REPO, Result, arguments, report
from rig_configs import study_rig

from pipe_conveyor_monitor.virtual_rig.case_run import case_cost, run_rig_case
from pipe_conveyor_monitor.virtual_rig.config import RigConfig, load_rig_config, rig_config_from
from pipe_conveyor_monitor.virtual_rig.engine import RunningProcesses, find_engine

SPHERES = 12_000
STUDY_RIG = REPO / "config" / "virtual_rig" / "study_rig.yaml"


def bed_of(spheres: int, seconds: float) -> RigConfig:
    """The study rig at 10 mm, its column as tall as ``spheres`` spheres make it, run for
    ``seconds`` of settling and as long of belt.
    """
    document = study_rig()
    packing = document["column"]["packing_fraction"]
    volume = spheres * math.pi / 6.0 * 0.01**3
    document["column"]["height"] = volume / (packing * math.pi * 0.125**2)
    document["sizes"] = {"diameters": [0.01], "spread": 0.05}
    document["patch"] = {"angle": math.pi / 2.0, "bottom": 0.05, "top": 0.1}
    document["time"] |= {"settle": seconds, "belt": seconds, "steady_from": seconds / 2.0}
    document["time"]["sample_period"] = seconds / 50.0
    return rig_config_from(document)


def particle_steps_per_second(config: RigConfig, ranks: int) -> tuple[float, int]:
    """LAMMPS's particle-steps per second of stepping, and the sphere count."""
    with tempfile.TemporaryDirectory() as directory:
        result = run_rig_case(
            config,
            config.cases[0],
            directory=Path(directory),
            engine=find_engine(),
            ranks=ranks,
            on_progress=lambda _spheres, _share: None,
            running=RunningProcesses(),
        )
    return result.particle_steps / result.loop_time, result.bed.spheres


def sweep_particle_steps(config: RigConfig) -> list[int]:
    """Particle-steps of each case of ``config``."""
    return [case_cost(config, case).particle_steps for case in config.cases]


def main() -> None:
    options = arguments(__doc__)
    cores = len(os.sched_getaffinity(0))
    config = bed_of(1_000 if options.smoke else SPHERES, 0.03 if options.smoke else 0.3)
    rows = []
    rates = {}
    for ranks in sorted({1, cores}):
        rate, spheres = particle_steps_per_second(config, ranks)
        rates[ranks] = rate
        rows.append(
            Result(
                benchmark="virtual_rig",
                figure=f"LAMMPS, {spheres} spheres of 10 mm, {ranks} MPI rank(s)",
                value=rate / 1e6,
                unit="M particle-steps/s",
                note=f"{1e6 / rate:.3f} us per particle-step",
            )
        )
    steps = sweep_particle_steps(load_rig_config(STUDY_RIG))
    # cases in parallel, one rank each: the longest case or the total over the cores
    longest = max(*steps, sum(steps) / cores)
    rows.append(
        Result(
            benchmark="virtual_rig",
            figure=f"study sweep estimate ({sum(steps) / 1e9:.2f} G particle-steps)",
            value=longest / rates[1] / 60.0,
            unit="min",
            note="from the 1-rank rate; the measured sweep is in the README",
        )
    )
    report(rows, options.json)


if __name__ == "__main__":
    main()
