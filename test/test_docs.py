"""The documentation's tables are the code's: each node's parameters as declared, on its
node's page, and the register maps as the supervisor and the site serve them (``make docs``
writes them there).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from parameter_tables import TABLES, table
from register_tables import PAGES

pytestmark = pytest.mark.unit

DOCS = Path(__file__).parents[1] / "docs"


@pytest.mark.parametrize("node", sorted(TABLES))
def test_each_nodes_page_shows_its_parameters_as_declared(node: str) -> None:
    assert table(TABLES[node]) in (DOCS / f"{node}.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("page", sorted(PAGES), ids=lambda page: page.name)
def test_each_register_page_shows_the_register_map_as_the_code_serves_it(page: Path) -> None:
    assert PAGES[page]() in page.read_text(encoding="utf-8")
