"""The documentation's parameter tables are the nodes' declarations, row for row, each on
its node's page (``make docs`` writes them there).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from parameter_tables import TABLES, table

pytestmark = pytest.mark.unit

DOCS = Path(__file__).parents[1] / "docs"


@pytest.mark.parametrize("node", sorted(TABLES))
def test_each_nodes_page_shows_its_parameters_as_declared(node: str) -> None:
    assert table(TABLES[node]) in (DOCS / f"{node}.md").read_text(encoding="utf-8")
