"""Reading .rrd files back in tests with rerun's own API (a catalog server on loopback)."""

from __future__ import annotations

from pathlib import Path

import pyarrow as pa
import rerun as rr

from pipe_conveyor_monitor.visualisation.rerun_sink import TIMELINE


def read_rrd(path: Path) -> pa.Table:
    """Every column of the recording, indexed by the stamp timeline."""
    with rr.server.Server(host="127.0.0.1", datasets={"rec": [str(path)]}) as server:
        client = server.client()  # client and dataset must outlive the query
        dataset = client.get_dataset("rec")
        return dataset.reader(index=TIMELINE).to_arrow_table()


def column_values(table: pa.Table, entity: str) -> list[float]:
    """The logged scalars of one entity, in timeline order."""
    (name,) = [n for n in table.column_names if n.startswith(f"{entity}:Scalars")]
    return [row[0] for row in table.column(name).to_pylist() if row is not None]
