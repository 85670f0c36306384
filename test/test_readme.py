"""The README's parameter tables are the nodes' declarations, row for row."""

from __future__ import annotations

from pathlib import Path

import pytest
from parameter_tables import TABLES, table

README = (Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("node", sorted(TABLES))
def test_the_readme_shows_each_nodes_parameters_as_declared(node: str) -> None:
    assert table(TABLES[node]) in README
