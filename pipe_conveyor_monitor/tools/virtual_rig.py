"""virtual_rig: the study's DEM experiment on LAMMPS, a size-force curve before a rig exists.

    virtual_rig CONFIG.yaml [--output DIR] [--jobs N] [--case NAME ...] [--yes]

For each case (one particle size, or a fractal size distribution, with each column and belt
speed the file lists) the tool sizes the sphere count from the column (or takes the count
it fixes), settles the bed on a floor in the tube, runs the belt past it and
reports the mean radial force on the patch over the steady window with its standard error
(batch means), beside the bed's static force and Janssen's expectation for it. Cases run in
parallel, ``--jobs`` at a time (the cores by default), each on cores / jobs MPI ranks.

Into DIR (``virtual_rig/<config name>`` by default): ``forces.csv`` (the columns
``calibrate`` reads, plus the standard error, the bed and the stiffness note),
``force_vs_size.png`` (or ``force_vs_depth``, ``_fill_ratio``, ``_belt_speed``: the sweep's
axis), and per case ``<case>.mcap`` and ``<case>.rrd`` (the force over time,
for the suite's review tools and the rerun viewer) and the LAMMPS files in ``<case>/``. An
unstable time step, a bad configuration, a missing engine or a directory another run is
using is one line on standard error and exit status 2. Before LAMMPS starts, each case's
spheres x steps (particle-steps) and the time they take at this machine's measured rate are
printed; a sweep estimated beyond 12 hours starts only with ``--yes``. A case that fails is
named and the
others go on (exit status 1). SIGTERM or Ctrl-C stops the runs; finished cases stay written,
and a case whose directory holds a finished run of the same input is read back, not run
again (so a stopped sweep goes on where it stopped).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import functools
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType

from pipe_conveyor_monitor.physics import janssen
from pipe_conveyor_monitor.tools.cli import REFUSED, refuse
from pipe_conveyor_monitor.tools.errors import ToolError
from pipe_conveyor_monitor.virtual_rig.case_run import (
    MEASURED_PARTICLE_STEPS_PER_S,
    CaseCost,
    CaseResult,
    case_cost,
    run_rig_case,
)
from pipe_conveyor_monitor.virtual_rig.config import RigCase, RigConfig, load_rig_config
from pipe_conveyor_monitor.virtual_rig.engine import Engine, RunningProcesses, find_engine
from pipe_conveyor_monitor.virtual_rig.errors import VirtualRigError
from pipe_conveyor_monitor.virtual_rig.laws import (
    RATE_TOLERANCE,
    DepthCase,
    RateCase,
    fit_janssen,
    fit_rate_law,
)
from pipe_conveyor_monitor.virtual_rig.outputs import (
    plot_axis,
    write_case_mcap,
    write_case_rrd,
    write_force_plot,
    write_results_csv,
)
from pipe_conveyor_monitor.virtual_rig.progress import ProgressBoard
from pipe_conveyor_monitor.virtual_rig.settled_bed import study_constants
from pipe_conveyor_monitor.virtual_rig.stability import check_time_step

__all__ = ["main"]

MAX_UNCONFIRMED_S = 12 * 3600.0
"""A sweep estimated beyond this starts only with --yes."""

LOCK_NAME = ".virtual_rig.lock"


def _arguments(argv: Sequence[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="virtual_rig", description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("config", type=Path, help="the rig's YAML configuration")
    parser.add_argument("--output", type=Path, help="results directory")
    parser.add_argument(
        "--jobs", type=_positive, help="cases run at once (default: the cores this may use)"
    )
    parser.add_argument(
        "--case", action="append", default=[], help="run only this case (repeatable)"
    )
    parser.add_argument(
        "--yes", action="store_true", help="start a sweep estimated beyond 12 hours"
    )
    return parser.parse_args(argv)


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text}: at least 1")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """Run the rig; 0 all cases done, 1 a case failed, 2 nothing could start."""
    arguments = _arguments(argv)
    try:
        config = load_rig_config(arguments.config)
        cases = _selected(config, arguments.case)
        step = check_time_step(config)
        cores = len(os.sched_getaffinity(0))
        jobs = max(1, min(arguments.jobs or cores, len(cases)))
        costs = [case_cost(config, case) for case in cases]
        estimate_s = _estimate_s(costs, jobs, ranks=max(1, cores // jobs))
        if estimate_s > MAX_UNCONFIRMED_S and not arguments.yes:
            raise ToolError(
                f"{arguments.config}: the sweep would take about {_duration(estimate_s)} here "
                f"({_costs(costs)}); run again with --yes to start it"
            )
        engine = find_engine()
        output = arguments.output or Path("virtual_rig") / config.name
        output.mkdir(parents=True, exist_ok=True)
        lock = _lock(output)
    except REFUSED as error:
        return refuse("virtual_rig", error)
    print(
        f"virtual_rig {config.name}: {len(cases)} case(s), {jobs} at a time, "
        f"{max(1, cores // jobs)} MPI rank(s) each; about {_duration(estimate_s)} at "
        f"{MEASURED_PARTICLE_STEPS_PER_S:.3g} particle-steps/s per rank"
    )
    for cost in costs:
        print(
            f"  {cost.case.name}: {cost.spheres:,d} spheres x {cost.steps:,d} steps = "
            f"{cost.particle_steps:.3g} particle-steps"
        )
    print(f"  {config.scaling_note}")
    print(
        f"  time step {step.step:.3g} s = {step.share:.3f} x the Rayleigh critical step "
        f"{step.critical_step:.3g} s"
    )
    try:
        return _run(
            config, costs, engine=engine, output=output, jobs=jobs, ranks=max(1, cores // jobs)
        )
    finally:
        lock.unlink(missing_ok=True)


def _estimate_s(costs: list[CaseCost], jobs: int, ranks: int) -> float:
    """The sweep's time (s): ``jobs`` at a time, the longest case first."""
    lanes = [0.0] * jobs
    for cost in sorted(costs, key=lambda c: -c.particle_steps):
        lanes[lanes.index(min(lanes))] += cost.seconds(ranks)
    return max(lanes)


def _duration(seconds: float) -> str:
    if seconds >= 2 * 86400:
        return f"{seconds / 86400:.0f} days"
    if seconds >= 2 * 3600:
        return f"{seconds / 3600:.0f} hours"
    return f"{seconds / 60:.0f} min"


def _costs(costs: list[CaseCost]) -> str:
    largest = max(costs, key=lambda c: c.particle_steps)
    return (
        f"{largest.case.name}: {largest.spheres:,d} spheres x {largest.steps:,d} steps = "
        f"{largest.particle_steps:.3g} particle-steps"
    )


def _selected(config: RigConfig, names: list[str]) -> list[RigCase]:
    known = {case.name: case for case in config.cases}
    unknown = [name for name in names if name not in known]
    if unknown:
        raise ToolError(f"no case {', '.join(unknown)}; the configuration has {', '.join(known)}")
    return [known[name] for name in names] if names else list(config.cases)


def _lock(output: Path) -> Path:
    """``output``'s lock, holding this process's id; one left by a run that has ended is
    taken over.

    Raises:
        ToolError: a running process holds it.
    """
    path = output / LOCK_NAME
    for _attempt in range(2):
        try:
            descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            holder = _holder(path)
            if holder is not None:
                raise ToolError(
                    f"{output} is in use by another virtual_rig (process {holder})"
                ) from None
            path.unlink(missing_ok=True)
            continue
        with os.fdopen(descriptor, "w") as stream:
            stream.write(f"{os.getpid()}\n")
        return path
    raise ToolError(f"{output}: cannot take the lock {path}")


def _holder(path: Path) -> int | None:
    """The live process that holds the lock at ``path``, or None."""
    try:
        pid = int(path.read_text(encoding="utf-8").strip())
        os.kill(pid, 0)
    except (OSError, ValueError):
        return None
    return pid


def _run(
    config: RigConfig,
    costs: list[CaseCost],
    *,
    engine: Engine,
    output: Path,
    jobs: int,
    ranks: int,
) -> int:
    running = RunningProcesses()

    def stop(signum: int, _frame: FrameType | None) -> None:
        print(f"virtual_rig: {signal.Signals(signum).name}: stopping the runs", file=sys.stderr)
        running.terminate_all()

    previous = {s: signal.signal(s, stop) for s in (signal.SIGTERM, signal.SIGINT)}
    board = ProgressBoard([cost.case.name for cost in costs], sys.stdout)
    started = time.monotonic()
    results: list[CaseResult] = []
    failed: list[str] = []
    try:
        with concurrent.futures.ThreadPoolExecutor(max_workers=jobs) as pool:
            # the longest runs first (the most particle-steps), so that the short ones fill
            # the cores at the end
            futures = {
                pool.submit(
                    run_rig_case,
                    config,
                    case,
                    directory=output / case.name,
                    engine=engine,
                    ranks=ranks,
                    on_progress=functools.partial(board.update, case.name),
                    running=running,
                ): case
                for case in (c.case for c in sorted(costs, key=lambda c: -c.particle_steps))
            }
            for future in concurrent.futures.as_completed(futures):
                case = futures[future]
                try:
                    result = future.result()
                    _write_case(config, output, result)
                except (VirtualRigError, OSError) as error:  # OSError: a full or failing disk
                    board.update(case.name, 0, 0.0, "failed")
                    failed.append(f"{case.name}: {error}")
                    continue
                results.append(result)
                board.update(
                    case.name, result.bed.spheres, 1.0, "reused" if result.reused else "done"
                )
                failed.extend(_written(write_results_csv, output / "forces.csv", config, results))
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    if len(results) > 1:
        plot = output / f"force_vs_{plot_axis(config).name}.png"
        failed.extend(_written(write_force_plot, plot, config, results))
    _report(config, _in_order(config, results), output, time.monotonic() - started)
    for line in failed:
        print(f"virtual_rig: failed: {line}", file=sys.stderr)
    return 1 if failed else 0


def _in_order(config: RigConfig, results: list[CaseResult]) -> list[CaseResult]:
    """The results in the configuration's order of cases (by size, column, belt speed)."""
    return sorted(results, key=lambda r: config.cases.index(r.case))


def _written(
    writer: Callable[[Path, RigConfig, Sequence[CaseResult]], None],
    path: Path,
    config: RigConfig,
    results: list[CaseResult],
) -> list[str]:
    """Write ``path`` with ``writer``; the failure, if any, as a line of the report."""
    try:
        writer(path, config, _in_order(config, results))
    except OSError as error:
        return [f"{path.name}: cannot write it: {error}"]
    return []


def _write_case(config: RigConfig, output: Path, result: CaseResult) -> None:
    write_case_mcap(output / f"{result.case.name}.mcap", config, result)
    write_case_rrd(output / f"{result.case.name}.rrd", config, result)


def _report(config: RigConfig, results: list[CaseResult], output: Path, elapsed: float) -> None:
    print()
    print(
        f"{'case':>24} {'spheres':>8} {'column m':>8} {'patch m':>11} {'packing':>7} "
        f"{'bed m':>6} {'force N':>8} {'+-SE':>6} "
        f"{'carried N':>9} {'at rest N':>9} {'Janssen N':>9} {'wall s':>7} {'Mps/s':>6}"
    )
    for r in results:
        print(
            f"{r.case.name:>24} {r.bed.spheres:>8d} {r.column_height:>8.3f} "
            f"{f'{r.patch.bottom:.3g}-{r.patch.top:.3g}':>11} {r.bed.packing_fraction:>7.3f} "
            f"{r.bed.height:>6.3f} {r.steady.mean:>8.2f} {r.steady.standard_error:>6.2f} "
            f"{r.expectation.carried_force:>9.2f} {r.static_force:>9.2f} "
            f"{r.expectation.force:>9.2f} {r.wall_time:>6.0f}{'*' if r.reused else ' '} "
            f"{r.particle_steps / r.loop_time / 1e6:>6.2f}"
        )
    if any(r.reused for r in results):
        print("  * LAMMPS's wall time of a run found finished for the same input, not run again")
    print(f"\n{len(results)} case(s) in {elapsed:.0f} s; results in {output}/forces.csv")
    print(
        f"  column: the height the case's amount stands for at packing "
        f"{config.cases[0].column.packing_fraction:g}; bed: the settled bed's; patch: m above "
        f"the floor\n"
        f"  force: mean radial force on the patch ({config.patch.angle:.4g} rad, "
        f"{_patch_place(config)}) with the belt running, from "
        f"{config.timing.steady_from:g} s after it started; carried: the stress at which the "
        "belt's friction carries the column, rho_b g D1 / (4 f2); at rest: the bed before the "
        "belt started; Janssen: eq. 7 for the bed at rest (n of eq. 2, Walker ordering)"
    )
    for line in _law_lines(config, results):
        print(line)


def _law_lines(config: RigConfig, results: list[CaseResult]) -> list[str]:
    """What a depth sweep or a rate sweep says about the model's laws (:mod:`laws`); a fit
    that cannot be made is one line saying why.
    """
    axis = plot_axis(config).name
    try:
        if axis == "depth" and len(results) >= 3:
            return _depth_lines(config, results)
        if axis == "fill_ratio" and len({r.case.column for r in results}) >= 2:
            return _rate_lines(results)
    except ValueError as error:
        return [f"{axis} law: no fit: {error}"]
    return []


def _rate_lines(results: list[CaseResult]) -> list[str]:
    fit = fit_rate_law(
        [
            RateCase(
                r.case.column.fill_ratio or math.nan,
                r.case.belt_speed,
                r.steady.mean,
                r.steady.standard_error,
            )
            for r in results
        ]
    )
    verdict = {True: "holds", False: f"fails by more than {RATE_TOLERANCE:g}"}
    speed = (
        f", m = {fit.speed_exponent:.3f} +- {fit.speed_error:.3f} (the model's 0: "
        f"{verdict[fit.speed_holds]})"
        if not math.isnan(fit.speed_error)
        else ""
    )
    return [
        f"rate law, F = C phi^k v^m over {fit.cases} cases (phi the fill ratio, v the belt "
        f"speed): k = {fit.fill_exponent:.3f} +- {fit.fill_error:.3f} (the model's 1: "
        f"{verdict[fit.fill_holds]}){speed}"
    ]


def _depth_lines(config: RigConfig, results: list[CaseResult]) -> list[str]:
    arc = config.patch.angle * config.tube_radius
    f2 = config.belt.friction
    constants = study_constants(config)
    n, coefficient = constants.stress_ratio, constants.coefficient
    bulk = sum(r.bed.bulk_density for r in results) / len(results)
    lines = [
        f"depth law, sigma(z) = sigma_inf (1 - exp(-z / lambda)) over {len(results)} cases "
        "(z below the bed's top, integrated over each patch; wall friction "
        "rho_b g D1 / (4 sigma_inf) and stress ratio sigma_inf / (rho_b g lambda), Janssen's):"
    ]
    measured = {
        "at rest": [(r.static_force, 0.0) for r in results],
        "belt running": [(r.steady.mean, r.steady.standard_error) for r in results],
    }
    for label, forces in measured.items():
        fit = fit_janssen(
            [
                DepthCase(
                    max(0.0, r.bed.height - r.patch.top),
                    max(0.0, r.bed.height - r.patch.bottom),
                    arc,
                    force,
                    error,
                )
                for r, (force, error) in zip(results, forces, strict=True)
            ]
        )
        lines.append(
            f"  {label:>12}: sigma_inf = {fit.saturation:.4g} +- {fit.saturation_error:.2g} Pa, "
            f"lambda = {fit.length:.3g} +- {fit.length_error:.2g} m: wall friction "
            f"{fit.wall_friction(bulk, config.inner_diameter):.3g}, stress ratio "
            f"{fit.stress_ratio(bulk):.3g}"
        )
    lines.append(
        f"  Janssen with the belt's friction f2 = {f2:g}: sigma_inf = rho_b g D1 / (4 f2) = "
        f"{bulk * janssen.STANDARD_GRAVITY * config.inner_diameter / (4.0 * f2):.4g} Pa "
        f"(rho_b {bulk:.0f} kg/m^3), lambda = D1 / (4 f2 n) = "
        f"{config.inner_diameter / (4.0 * f2 * n):.3g} m (n = {n:.3f}, eq. 2, Walker); "
        f"eq. 5-6: a' = {coefficient:.3g} 1/m"
        + (", no saturation" if coefficient <= 0.0 else f", lambda = {1.0 / coefficient:.3g} m")
    )
    return lines


def _patch_place(config: RigConfig) -> str:
    patch = config.patch
    if patch.length is not None:
        return f"{patch.length:g} m at each column's mid-height"
    return f"{patch.bottom:g}-{patch.top:g} m"


if __name__ == "__main__":
    sys.exit(main())
