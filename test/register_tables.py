"""The register maps as the docs show them, rendered from the code: the supervisor's alarm
registers (fieldbus/alarm_registers.py) on docs/supervisor.md and the site registers
(fieldbus/site_registers.py) on docs/site.md (``make docs`` writes them, test/test_docs.py
holds them).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from pipe_conveyor_monitor.fieldbus import alarm_registers as alarm
from pipe_conveyor_monitor.fieldbus import site_registers as site
from pipe_conveyor_monitor.fieldbus.alarm_registers import Field

__all__ = ["PAGES", "rewrite_page"]

DOCS = Path(__file__).parents[1] / "docs"
HEADER = "| {key} | name | type | unit | meaning |\n|---|---|---|---|---|"
MARKER = "<!-- register map -->"
BLOCK_INTRO = " starts at "
"""The words of the lines that introduce a block's table."""


def _span(start: int, field: Field) -> str:
    last = start + field.type.registers - 1
    return str(start) if last == start else f"{start}-{last}"


def _table(fields: Sequence[Field], key: str) -> str:
    rows = [
        f"| {_span(f.address, f) if key == 'address' else f'+{_span(f.address, f)}'} "
        f"| `{f.name}` | {f.type.value} | {f.unit} | {f.description} |"
        for f in fields
    ]
    return "\n".join([HEADER.format(key=key), *rows])


def supervisor_tables() -> str:
    """The header's registers, then one gauge slot's and the station block's (at their
    offsets).
    """
    return (
        _table(alarm.HEADER_FIELDS, "address")
        + f"\n\nGauge slot k{BLOCK_INTRO}{alarm.FIRST_GAUGE_ADDRESS} + {alarm.GAUGE_STRIDE} k:\n\n"
        + _table(alarm.GAUGE_FIELDS, "offset")
        + f"\n\nThe station block{BLOCK_INTRO}{alarm.FIRST_STATION_ADDRESS}:\n\n"
        + _table(alarm.STATION_FIELDS, "offset")
    )


def site_tables() -> str:
    """The header's registers, one conveyor slot's, and one gauge block's of a conveyor."""
    conveyor = f"{site.FIRST_CONVEYOR_ADDRESS} + {site.CONVEYOR_STRIDE} k"
    return (
        _table(site.SITE_HEADER_FIELDS, "address")
        + f"\n\nConveyor slot k{BLOCK_INTRO}{conveyor}:\n\n"
        + _table(site.CONVEYOR_FIELDS, "offset")
        + f"\n\nGauge g of conveyor slot k{BLOCK_INTRO}{conveyor} + {site.FIRST_GAUGE_OFFSET} + "
        f"{site.SITE_GAUGE_STRIDE} g (g < {site.GAUGES_PER_CONVEYOR}):\n\n"
        + _table(site.SITE_GAUGE_FIELDS, "offset")
    )


PAGES: dict[Path, Callable[[], str]] = {
    DOCS / "supervisor.md": supervisor_tables,
    DOCS / "site.md": site_tables,
}


def rewrite_page(page: Path) -> None:
    """Replace the tables after the page's ``<!-- register map -->`` line."""
    lines = page.read_text(encoding="utf-8").split("\n")
    start = lines.index(MARKER) + 1
    end = start
    while end < len(lines) and (
        lines[end].startswith("|") or lines[end] == "" or BLOCK_INTRO in lines[end]
    ):
        end += 1
    while lines[end - 1] == "":
        end -= 1
    lines[start:end] = PAGES[page]().split("\n")
    page.write_text("\n".join(lines), encoding="utf-8")


if __name__ == "__main__":  # make docs
    for page in PAGES:
        rewrite_page(page)
        print(f"{page.name}: the register map rewritten")
