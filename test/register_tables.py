"""The alarm register map as docs/supervisor.md shows it, rendered from
fieldbus/alarm_registers.py (``make docs`` writes it, test/test_docs.py holds it).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pipe_conveyor_monitor.fieldbus.alarm_registers import (
    FIRST_GAUGE_ADDRESS,
    GAUGE_FIELDS,
    GAUGE_STRIDE,
    HEADER_FIELDS,
    Field,
)

__all__ = ["PAGE", "rewrite_page", "tables"]

PAGE = Path(__file__).parents[1] / "docs" / "supervisor.md"
HEADER = "| {key} | name | type | unit | meaning |\n|---|---|---|---|---|"


def _span(start: int, field: Field) -> str:
    last = start + field.type.registers - 1
    return str(start) if last == start else f"{start}-{last}"


def _table(fields: Sequence[Field], key: str, base: int = 0) -> str:
    rows = [
        f"| {_span(base + f.address, f) if key == 'address' else f'+{_span(f.address, f)}'} "
        f"| `{f.name}` | {f.type.value} | {f.unit} | {f.description} |"
        for f in fields
    ]
    return "\n".join([HEADER.format(key=key), *rows])


def tables() -> str:
    """The header's registers, then one gauge slot's (at its offsets)."""
    return (
        _table(HEADER_FIELDS, "address")
        + f"\n\nGauge slot k starts at {FIRST_GAUGE_ADDRESS} + {GAUGE_STRIDE} k:\n\n"
        + _table(GAUGE_FIELDS, "offset")
    )


def rewrite_page(page: Path = PAGE) -> None:
    """Replace the tables after the page's ``<!-- register map -->`` line."""
    lines = page.read_text(encoding="utf-8").split("\n")
    start = lines.index("<!-- register map -->") + 1
    end = start
    while end < len(lines) and (
        lines[end].startswith("|")
        or lines[end] == ""
        or lines[end].startswith("Gauge slot k starts at")
    ):
        end += 1
    while lines[end - 1] == "":
        end -= 1
    lines[start:end] = tables().split("\n")
    page.write_text("\n".join(lines), encoding="utf-8")


if __name__ == "__main__":  # make docs
    rewrite_page()
    print(f"{PAGE.name}: the register map rewritten")
