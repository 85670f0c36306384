"""Each node's parameter table as its page in docs/ shows it, rendered from the declarations."""

from __future__ import annotations

import enum
import math
from pathlib import Path

from pipe_conveyor_monitor.nodes.lateral_force_model import PARAMETERS as MODEL_NODE_PARAMETERS
from pipe_conveyor_monitor.nodes.plant_feed import PLANT_FEED_PARAMETERS
from pipe_conveyor_monitor.nodes.ros_parameters import NodeParameter
from pipe_conveyor_monitor.nodes.site import PARAMETERS as SITE_PARAMETERS
from pipe_conveyor_monitor.nodes.strain_sensor_parameters import STRAIN_SENSOR_PARAMETERS
from pipe_conveyor_monitor.nodes.supervisor_parameters import SUPERVISOR_PARAMETERS

HEADER = "| parameter | default | unit | range | meaning |\n|---|---|---|---|---|"


def _number(value: float) -> str:
    """Whole numbers written out (1099511627776, not 1.09951e+12), others as %g."""
    if float(value).is_integer():
        return str(int(value))
    return f"{value:g}"


def _value(value: object) -> str:
    if isinstance(value, enum.Enum):
        return _value(value.value)
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float | int):
        return _number(value)
    if isinstance(value, list):
        return f"`[{', '.join(_value(v) if v != '' else repr(v) for v in value)}]`"
    return str(value) if value != "" else '""'


def _row(name: str, parameter: NodeParameter) -> str:
    spec = parameter.spec
    words = ", ".join(f"`{c}`" for c in spec.choices)
    span = (
        f"[{_number(spec.low)}, {_number(spec.high)}]"
        if math.isfinite(spec.low) and math.isfinite(spec.high)
        else ""
    )
    allowed = f"{span} or {words}" if parameter.is_number_or_word else words or span
    meaning = spec.description + (" (read-only)" if spec.read_only else "")
    return f"| `{name}` | {_value(parameter.default)} | {spec.unit} | {allowed} | {meaning} |"


def table(parameters: dict[str, NodeParameter]) -> str:
    """The Markdown table of ``parameters``, in declaration order."""
    return "\n".join([HEADER, *(_row(name, p) for name, p in parameters.items())])


TABLES = {
    "lateral_force_model": MODEL_NODE_PARAMETERS,
    "strain_sensor": STRAIN_SENSOR_PARAMETERS,
    "supervisor": SUPERVISOR_PARAMETERS,
    "plant_feed": PLANT_FEED_PARAMETERS,
    "site": SITE_PARAMETERS,
}


def rewrite_page(page: Path, parameters: dict[str, NodeParameter]) -> None:
    """Replace the parameter table on ``page`` (the rows after its header) with the one
    the declarations give.
    """
    lines = page.read_text(encoding="utf-8").split("\n")
    start = lines.index(HEADER.split("\n", maxsplit=1)[0])
    end = start + 2
    while end < len(lines) and lines[end].startswith("| `"):
        end += 1
    lines[start:end] = table(parameters).split("\n")
    page.write_text("\n".join(lines), encoding="utf-8")


if __name__ == "__main__":  # make docs: each node's page, docs/<node>.md
    docs = Path(__file__).parents[1] / "docs"
    for node, parameters in TABLES.items():
        rewrite_page(docs / f"{node}.md", parameters)
        print(f"docs/{node}.md: {len(parameters)} parameters")
