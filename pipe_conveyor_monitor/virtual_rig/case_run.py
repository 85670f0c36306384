"""One case from start to result: draw the spheres, write the LAMMPS input, run it, read
the settled bed and the patch force back. A run that finished in the case's directory for
the same input (script and spheres) is read back instead of run again: a sweep stopped
half-way goes on where it stopped.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np

from pipe_conveyor_monitor.virtual_rig.config import PatchSpan, RigCase, RigConfig
from pipe_conveyor_monitor.virtual_rig.engine import (
    Engine,
    FinishedLog,
    RunningProcesses,
    finished_log,
    run_case,
)
from pipe_conveyor_monitor.virtual_rig.errors import SimulationFailedError
from pipe_conveyor_monitor.virtual_rig.lammps_input import (
    CaseFiles,
    CaseInput,
    case_input,
    holds,
    write_case,
)
from pipe_conveyor_monitor.virtual_rig.packing import case_diameters, column_height, loose_bed
from pipe_conveyor_monitor.virtual_rig.settled_bed import (
    JanssenExpectation,
    SettledBed,
    janssen_expectation,
    read_settled_bed,
)
from pipe_conveyor_monitor.virtual_rig.wall_force import (
    ForceSeries,
    SteadyMean,
    batch_means,
    read_force_series,
)

__all__ = [
    "MEASURED_PARTICLE_STEPS_PER_S",
    "STATIC_SHARE",
    "CaseCost",
    "CaseResult",
    "case_cost",
    "run_rig_case",
]

STATIC_SHARE = 0.1
"""The static-bed force is the mean over this last share of the settling."""
MEASURED_PARTICLE_STEPS_PER_S = 4.66e5
"""LAMMPS's rate on one MPI rank of this machine: the study rig's 10 mm case, 61,719 spheres
x 21,667 steps in 2868 s, two cases at a time on its 2 cores (2026-12-17)."""


@dataclasses.dataclass(frozen=True)
class CaseCost:
    """What a case will take: its spheres and steps, before anything runs."""

    case: RigCase
    spheres: int
    steps: int
    column_height: float

    @property
    def particle_steps(self) -> int:
        return self.spheres * self.steps

    def seconds(self, ranks: int) -> float:
        """The run's time (s) on ``ranks`` MPI ranks at the measured rate."""
        return self.particle_steps / (MEASURED_PARTICLE_STEPS_PER_S * ranks)


def case_cost(config: RigConfig, case: RigCase) -> CaseCost:
    """The spheres ``case`` will hold (drawn as its run draws them), its steps and its
    column's height (m).

    Raises:
        RigConfigError: the column would need more spheres than the rig takes.
    """
    given, height = _case_input(config, case, CaseFiles(Path(case.name)))
    return CaseCost(case, given.spheres, given.plan.total_steps, height)


def _same_bed(one: RigCase, other: RigCase) -> bool:
    return (one.diameter, one.spread, one.fractal, one.column) == (
        other.diameter,
        other.spread,
        other.fractal,
        other.column,
    )


def _case_input(config: RigConfig, case: RigCase, files: CaseFiles) -> tuple[CaseInput, float]:
    """The case's LAMMPS input and its column's height (m). Its spheres come from the seed
    and the first case of its size and column: cases that differ only in belt speed start
    from the same bed.
    """
    first = next(i for i, other in enumerate(config.cases) if _same_bed(other, case))
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, first]))
    diameters = case_diameters(config, case, rng)
    height = column_height(config, case, diameters)
    bed = loose_bed(diameters, config.tube_radius, rng)
    return case_input(config, case, bed, files, column_height=height), height


@dataclasses.dataclass(frozen=True)
class CaseResult:
    """A case's outcome: the settled bed, the force over time, the steady mean with the belt
    running, the static-bed force (N) before it started, Janssen's expectations, the
    column's height (m) the case's amount stands for and its patch, the particle-steps
    simulated, LAMMPS's wall time and stepping time (s), the engine that ran
    it, and whether the run was one found finished in the case's directory for the same
    input.
    """

    case: RigCase
    bed: SettledBed
    series: ForceSeries
    steady: SteadyMean
    static_force: float
    expectation: JanssenExpectation
    column_height: float
    patch: PatchSpan
    particle_steps: int
    wall_time: float
    loop_time: float
    engine: str
    reused: bool


def run_rig_case(
    config: RigConfig,
    case: RigCase,
    *,
    directory: Path,
    engine: Engine,
    ranks: int,
    on_progress: Callable[[int, float], None],
    running: RunningProcesses,
) -> CaseResult:
    """Run ``case`` in ``directory``; ``on_progress`` gets the sphere count and the share
    done (0-1).

    Raises:
        SimulationFailedError: the run failed or gave no usable force.
    """
    files = CaseFiles(directory)
    given, height = _case_input(config, case, files)
    plan = given.plan
    log = finished_log(files.log) if holds(files, given) else None
    reused = log is not None
    if log is None:
        write_case(files, given)
        run_case(
            engine,
            directory,
            files.script,
            ranks=ranks,
            on_progress=lambda step, spheres: on_progress(spheres, step / plan.total_steps),
            expected_spheres=given.spheres,
            running=running,
        )
        log = finished_log(files.log)
        if log is None:
            raise SimulationFailedError(f"{files.log}: LAMMPS ended without its closing line")
    return _result(config, case, files, given=given, height=height, log=log, reused=reused)


def _result(
    config: RigConfig,
    case: RigCase,
    files: CaseFiles,
    *,
    given: CaseInput,
    height: float,
    log: FinishedLog,
    reused: bool,
) -> CaseResult:
    plan = given.plan
    step = config.timing.step
    belt_start = plan.settle_steps * step
    series = read_force_series(files.force, step, belt_start)
    settled = read_settled_bed(files.bed, config)
    static = series.between(belt_start * (1.0 - STATIC_SHARE), belt_start)
    if len(static) == 0:
        raise SimulationFailedError(
            f"{files.force}: no force sample in the last {STATIC_SHARE:.0%} of settling: "
            "settle longer or sample more often"
        )
    end = series.time[-1]
    steady = batch_means(series.between(belt_start + config.timing.steady_from, end))
    return CaseResult(
        case=case,
        bed=settled,
        series=series,
        steady=steady,
        static_force=float(static.mean()),
        expectation=janssen_expectation(config, settled, given.patch),
        column_height=height,
        patch=given.patch,
        particle_steps=given.spheres * plan.total_steps,
        wall_time=log.wall_time,
        loop_time=log.loop_time,
        engine=f"{log.version}, pair_style granular",
        reused=reused,
    )
