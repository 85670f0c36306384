"""The supervisor's signals on a rerun timeline, and the blueprint that lays them out.

Entities (all scalars SI): ``/conveyor/force/measured/<gauge>`` and
``/conveyor/force/predicted`` (N) with ``/conveyor/force/absolute_limit`` (N),
``/conveyor/strain/<gauge>`` (1), ``/conveyor/feed/fill_ratio`` (1),
``/conveyor/feed/particle_size`` (m), ``/conveyor/feed/mass_flow`` (kg/s), and the
warnings as a text log ``/conveyor/warnings``; with a station, ``/conveyor/station/<name>/
overlap_offset`` (rad) and ``.../imbalance`` (1) over time and ``.../rollers``, each roller's
force over its baseline (N) as bars in ring order, beside the force plot. The timeline
``stamp`` carries the message stamps. Sinks: none, spawn (a local viewer), connect (a
viewer's gRPC URL), save (an .rrd file), serve (a viewer with web server on 127.0.0.1 only).
For spawn and serve the viewer is a child process bound to 127.0.0.1 that ends with the
sink, and, where util-linux's setpriv exists, with this process whatever ends it.

Rerun is a view, never a dependency of monitoring: the first failure of any call is kept as
:attr:`RerunSink.failure` and the sink stops logging; nothing is raised to the caller.
"""

from __future__ import annotations

import dataclasses
import enum
import os
import shutil
import subprocess
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # rerun is imported where it is used: a node without a sink never loads it
    import rerun as rr
    import rerun.blueprint as rrb

from pipe_conveyor_monitor.core.levels import HealthReport, Level
from pipe_conveyor_monitor.core.settings import setting

__all__ = [
    "ABSOLUTE_LIMIT",
    "FEED",
    "MEASURED_FORCE",
    "PREDICTED_FORCE",
    "STRAIN",
    "WARNINGS",
    "RerunSettings",
    "RerunSink",
    "SinkMode",
    "blueprint",
    "join_rrd_pieces",
    "rerun_binary",
]

TIMELINE = "stamp"
MEASURED_FORCE = "/conveyor/force/measured/{}"
"""A gauge's measured force (N); ``.format(gauge)``."""
STRAIN = "/conveyor/strain/{}"
"""A gauge's filtered strain (1); ``.format(gauge)``."""
FEED = "/conveyor/feed/{}"
"""A feed value; ``.format(name)``: fill_ratio (1), particle_size (m), mass_flow (kg/s)."""
PREDICTED_FORCE = "/conveyor/force/predicted"
ABSOLUTE_LIMIT = "/conveyor/force/absolute_limit"
WARNINGS = "/conveyor/warnings"


class SinkMode(enum.Enum):
    """Where the stream goes."""

    NONE = "none"
    SPAWN = "spawn"
    CONNECT = "connect"
    SAVE = "save"
    SERVE = "serve"
    BYTES = "bytes"
    """The encoded stream kept for the caller to write (:meth:`RerunSink.take`): rerun's own
    file sink blocks for good when the disk is full as it starts (rerun-sdk 0.41)."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class RerunSettings:
    """Sink, its URL (connect), .rrd path (save) or ports (serve: gRPC and web viewer)."""

    mode: SinkMode = setting(
        SinkMode.NONE,
        "rerun sink",
        # bytes: the exports' own writing, not a node's sink
        choices=tuple(m.value for m in SinkMode if m is not SinkMode.BYTES),
        read_only=True,
    )
    url: str = setting(
        "rerun+http://127.0.0.1:9876/proxy", "viewer gRPC URL (mode connect)", read_only=True
    )
    path: Path = setting(Path("recordings/monitor.rrd"), ".rrd file (mode save)", read_only=True)
    grpc_port: int = setting(
        9876, "gRPC port on 127.0.0.1 (mode serve)", "1", 1, 65535, read_only=True
    )
    web_port: int = setting(
        9090, "web viewer port on 127.0.0.1 (mode serve)", "1", 1, 65535, read_only=True
    )
    application_id: str = "pipe_conveyor_monitor"


def blueprint(stations: Sequence[str] = ()) -> rrb.Blueprint:
    """Measured vs predicted force with the limit in one view (with each station's pattern
    beside it); strain; feed; warnings.
    """
    import rerun.blueprint as rrb  # noqa: PLC0415 (only where a sink is used)

    forces = rrb.TimeSeriesView(
        origin="/conveyor/force", name="lateral force: measured vs predicted (N)"
    )
    station_views = [
        rrb.Vertical(
            rrb.BarChartView(
                origin=f"/conveyor/station/{name}/rollers", name=f"{name}: rollers (N)"
            ),
            rrb.TimeSeriesView(
                origin=f"/conveyor/station/{name}",
                name=f"{name}: overlap offset (rad), imbalance (1)",
                contents=[
                    f"/conveyor/station/{name}/overlap_offset",
                    f"/conveyor/station/{name}/imbalance",
                ],
            ),
        )
        for name in stations
    ]
    top = rrb.Horizontal(forces, *station_views, column_shares=[2] + [1] * len(station_views))
    return rrb.Blueprint(
        rrb.Vertical(
            top if station_views else forces,
            rrb.Horizontal(
                rrb.TimeSeriesView(origin="/conveyor/strain", name="strain"),
                rrb.TimeSeriesView(
                    origin="/conveyor/feed",
                    name="fill ratio",
                    contents="/conveyor/feed/fill_ratio",
                ),
            ),
            rrb.TextLogView(origin="/conveyor/warnings", name="warnings"),
            row_shares=[3, 2, 1],
        ),
        collapse_panels=True,
    )


def rerun_binary() -> str:
    """The rerun binary (the viewer, and the ``rrd`` tools): rerun-sdk's ``rerun`` command
    is a Python script that runs it as a child (which a signal to the script would not
    reach), so take the binary.
    """
    import rerun_cli  # noqa: PLC0415 (only where a viewer is started)

    return str(Path(rerun_cli.__file__).parent / "rerun")


def join_rrd_pieces(pieces: Path, path: Path) -> None:
    """The BYTES stream written to ``pieces`` as it was taken, part by part, made one .rrd
    at ``path`` by ``rerun rrd merge`` (a process of its own: it holds the recording while
    it writes it again, 158 MB for a 39 MB file). Each read of rerun's binary stream ends a
    part whose manifest counts its offsets from that part's start (rerun-sdk 0.41): the
    parts joined as they are, rerun's own ``rrd verify`` and its catalog server refuse the
    file ("Corrupt RRD manifest"), and ``rerun rrd route`` panics on them.

    Raises:
        OSError: the joined file could not be written, with rerun's reason.
    """
    done = subprocess.run(
        [rerun_binary(), "rrd", "merge", str(pieces), "--output", str(path)],
        env=os.environ | {"CI": "1"},  # keeps rerun's analytics off
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        reason = (done.stderr.strip().splitlines() or ["no reason given"])[-1]
        raise OSError(f"cannot write {path}: rerun rrd merge: {reason}")


def _start_viewer(arguments: list[str]) -> subprocess.Popen[bytes]:
    """The rerun viewer binary of this environment, with analytics off; under setpriv
    (util-linux) it gets SIGTERM when this process dies, however it dies.
    """
    command = [rerun_binary(), *arguments]
    setpriv = shutil.which("setpriv")
    if setpriv is not None:
        command = [setpriv, "--pdeathsig", "TERM", *command]
    return subprocess.Popen(
        command,
        env=os.environ | {"CI": "1"},  # keeps the viewer's analytics off
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


class RerunSink:
    """Logs to one rerun recording stream; silent after its first failure."""

    def __init__(self, settings: RerunSettings, stations: Sequence[str] = ()) -> None:
        self.settings = settings
        self._blueprint_stations = tuple(stations)
        self.failure: str | None = None
        self._viewer: subprocess.Popen[bytes] | None = None
        self._stream: rr.RecordingStream | None = None
        self._bytes: rr.BinaryStream | None = None
        if settings.mode is SinkMode.NONE:
            return
        try:
            self._stream = self._open(settings)
            self._stream.send_blueprint(blueprint(self._blueprint_stations))
        except (
            Exception
        ) as error:  # rerun's failures, whatever their type, must not stop monitoring
            self._fail(error)

    def report(self) -> HealthReport:
        """The viewer's status: WARN with the first failure, OK otherwise."""
        mode = self.settings.mode.value
        return HealthReport(
            level=Level.OK if self.failure is None else Level.WARN,
            message=self.failure or f"rerun {mode}",
            values={"mode": mode, "failure": self.failure or ""},
        )

    @property
    def active(self) -> bool:
        """Logging (a sink is configured and has not failed)."""
        return self._stream is not None and self.failure is None

    def _open(self, settings: RerunSettings) -> rr.RecordingStream:
        import rerun as rr  # noqa: PLC0415 (only where a sink is used)

        stream = rr.RecordingStream(settings.application_id)
        if settings.mode is SinkMode.SAVE:
            settings.path.parent.mkdir(parents=True, exist_ok=True)
            stream.save(settings.path, default_blueprint=blueprint(self._blueprint_stations))
        elif settings.mode is SinkMode.BYTES:
            self._bytes = rr.binary_stream(recording=stream)
        elif settings.mode is SinkMode.CONNECT:
            stream.connect_grpc(settings.url, default_blueprint=blueprint(self._blueprint_stations))
        else:  # SPAWN and SERVE: the viewer binary, bound to loopback (rerun's own server
            # binds every interface), started here so that it ends with this process
            serve = ["--serve-web", "--web-viewer-port", str(settings.web_port)]
            self._viewer = _start_viewer(
                [
                    *(serve if settings.mode is SinkMode.SERVE else []),
                    "--bind",
                    "127.0.0.1",
                    "--port",
                    str(settings.grpc_port),
                ]
            )
            stream.connect_grpc(
                f"rerun+http://127.0.0.1:{settings.grpc_port}/proxy",
                default_blueprint=blueprint(self._blueprint_stations),
            )
        return stream

    @property
    def viewer_pid(self) -> int | None:
        """The process id of the viewer started for spawn or serve (None: none)."""
        return None if self._viewer is None else self._viewer.pid

    def _scalar(self, entity: str, stamp_ns: int, value: float) -> None:
        """One value of a time series at ``stamp_ns`` (nothing is built without a sink: the
        supervisor calls this for every message).
        """
        if self.active:
            import rerun as rr  # noqa: PLC0415 (loaded by _open already)

            self._log(entity, stamp_ns, rr.Scalars(value))

    def measured_force(self, gauge: str, stamp_ns: int, force: float) -> None:
        """Measured lateral force (N) of a gauge."""
        self._scalar(MEASURED_FORCE.format(gauge), stamp_ns, force)

    def strain(self, gauge: str, stamp_ns: int, strain: float) -> None:
        """Filtered strain (1) of a gauge."""
        self._scalar(STRAIN.format(gauge), stamp_ns, strain)

    def feed(self, name: str, stamp_ns: int, value: float) -> None:
        """A feed value: fill_ratio (1), particle_size (m) or mass_flow (kg/s)."""
        self._scalar(FEED.format(name), stamp_ns, value)

    def predicted_force(self, stamp_ns: int, force: float, absolute_limit: float) -> None:
        """Predicted lateral force (N), with the absolute limit (N) drawn alongside."""
        self._scalar(PREDICTED_FORCE, stamp_ns, force)
        self._scalar(ABSOLUTE_LIMIT, stamp_ns, absolute_limit)

    def station(
        self,
        name: str,
        stamp_ns: int,
        *,
        overlap_offset: float | None,
        imbalance: float | None,
        rollers: Sequence[float],
    ) -> None:
        """A station's pattern: the overlap's offset from its set place (rad), the imbalance
        (1), each roller's force over its baseline (N, in ring order); None: not known.
        """
        if overlap_offset is not None:
            self._scalar(f"/conveyor/station/{name}/overlap_offset", stamp_ns, overlap_offset)
        if imbalance is not None:
            self._scalar(f"/conveyor/station/{name}/imbalance", stamp_ns, imbalance)
        if self.active:
            import rerun as rr  # noqa: PLC0415 (loaded by _open already)

            self._log(f"/conveyor/station/{name}/rollers", stamp_ns, rr.BarChart(list(rollers)))

    def warning(self, stamp_ns: int, text: str, level: str) -> None:
        """A text log entry (level: rerun's names, e.g. WARN, ERROR, INFO)."""
        if self.active:
            import rerun as rr  # noqa: PLC0415 (loaded by _open already)

            self._log(WARNINGS, stamp_ns, rr.TextLog(text, level=level))

    def send_scalars(
        self, entity: str, stamps_ns: npt.NDArray[np.int64], values: npt.NDArray[np.float64]
    ) -> None:
        """A time series of ``entity`` at once (rerun's columns: one call, not one a value),
        as :meth:`_scalar` logs it value by value.
        """
        if self.active:
            import rerun as rr  # noqa: PLC0415 (loaded by _open already)

            self._send(entity, stamps_ns, rr.Scalars.columns(scalars=values))

    def send_warnings(
        self, stamps_ns: npt.NDArray[np.int64], texts: Sequence[str], levels: Sequence[str]
    ) -> None:
        """Text log entries at once, as :meth:`warning` logs them one by one."""
        if self.active:
            import rerun as rr  # noqa: PLC0415 (loaded by _open already)

            self._send(WARNINGS, stamps_ns, rr.TextLog.columns(text=texts, level=levels))

    def close(self) -> None:
        """Flush and end the stream (and a served viewer)."""
        if self._stream is not None:
            try:
                self._stream.flush(timeout_sec=5.0)
                self._stream.disconnect()
            except Exception as error:  # as above
                self._fail(error)
            self._stream = None
        if self._viewer is not None:
            self._viewer.terminate()
            try:
                self._viewer.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._viewer.kill()
                self._viewer.wait(timeout=10)
            self._viewer = None

    def take(self) -> bytes:
        """The encoded stream since the last call (BYTES mode; empty otherwise). After
        :meth:`close`, the rest of it, end-of-stream marker included.
        """
        if self._bytes is None:
            return b""
        try:
            return self._bytes.read(flush=True) or b""
        except Exception as error:  # as above
            self._fail(error)
            return b""

    def _log(self, entity: str, stamp_ns: int, archetype: rr.AsComponents) -> None:
        if not self.active or self._stream is None:
            return
        try:
            self._stream.set_time(TIMELINE, timestamp=np.datetime64(stamp_ns, "ns"))
            self._stream.log(entity, archetype)
        except Exception as error:  # as above
            self._fail(error)

    def _send(self, entity: str, stamps_ns: npt.NDArray[np.int64], columns: Iterable[Any]) -> None:
        if not self.active or self._stream is None:
            return
        import rerun as rr  # noqa: PLC0415 (loaded by _open already)

        try:
            times = rr.TimeColumn(TIMELINE, timestamp=stamps_ns.astype("datetime64[ns]"))
            rr.send_columns(entity, indexes=[times], columns=columns, recording=self._stream)
        except Exception as error:  # as above
            self._fail(error)

    def _fail(self, error: Exception) -> None:
        self.failure = f"rerun {self.settings.mode.value}: {type(error).__name__}: {error}"
