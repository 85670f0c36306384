"""Every marked command sample in docs/ is what its command prints today (``make docs``
rewrites them).
"""

from __future__ import annotations

import pytest
from doc_samples import DOCS, Sample, samples

pytestmark = pytest.mark.process

SAMPLES = [sample for page in sorted(DOCS.glob("*.md")) for sample in samples(page)]


def test_the_docs_hold_samples_to_check() -> None:
    assert len(SAMPLES) >= 4


@pytest.mark.parametrize("sample", SAMPLES, ids=lambda s: f"{s.page.name}:{s.line}")
def test_a_sample_is_what_its_command_prints(sample: Sample) -> None:
    assert sample.text == sample.printed(), f"{sample.page}:{sample.line}: run make docs"
