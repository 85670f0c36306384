"""Command samples in docs/, kept true by running them.

A fenced block right after a line ``<!-- sample: COMMAND -->`` is what COMMAND prints
(standard output, then standard error) when run from the checkout with the venv's commands
first on the PATH, under ``$ COMMAND``. ``make docs`` (``python test/doc_samples.py``)
rewrites every such block; test/test_doc_samples.py fails on one that is no longer what its
command prints.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

__all__ = ["DOCS", "REPO", "Sample", "rewrite", "samples"]

REPO = Path(__file__).parents[1]
DOCS = REPO / "docs"
MARKER = re.compile(r"^<!-- sample: (.+) -->$")


class Sample:
    """One marked block: its page, the line of its marker, its command and its text."""

    def __init__(self, page: Path, line: int, command: str, text: str) -> None:
        self.page = page
        self.line = line
        self.command = command
        self.text = text

    def printed(self) -> str:
        """What the block should hold: ``$ COMMAND`` and what the command prints now."""
        bin_directory = Path(sys.prefix) / "bin"
        done = subprocess.run(
            shlex.split(self.command),
            cwd=REPO,
            env=os.environ | {"PATH": f"{bin_directory}:{os.environ['PATH']}"},
            capture_output=True,
            text=True,
            timeout=120,
            check=False,
        )
        return f"$ {self.command}\n{done.stdout}{done.stderr}".rstrip("\n")


def samples(page: Path) -> list[Sample]:
    """The marked blocks of ``page``."""
    lines = page.read_text(encoding="utf-8").split("\n")
    found = []
    for k, line in enumerate(lines):
        marker = MARKER.match(line)
        if marker is None:
            continue
        if lines[k + 1] != "```":
            raise ValueError(f"{page}:{k + 1}: a sample marker must precede a ``` block")
        end = lines.index("```", k + 2)
        found.append(Sample(page, k + 1, marker.group(1), "\n".join(lines[k + 2 : end])))
    return found


def rewrite(page: Path) -> int:
    """Rewrite every marked block of ``page``; how many changed."""
    lines = page.read_text(encoding="utf-8").split("\n")
    changed = 0
    for sample in reversed(samples(page)):  # from the end: earlier line numbers stay true
        now = sample.printed()
        if now != sample.text:
            first = sample.line + 1  # the block's first line, after its opening fence
            lines[first : lines.index("```", first)] = now.split("\n")
            changed += 1
    page.write_text("\n".join(lines), encoding="utf-8")
    return changed


if __name__ == "__main__":  # make docs
    for page in sorted(DOCS.glob("*.md")):
        if count := rewrite(page):
            print(f"{page.relative_to(REPO)}: {count} sample(s) rewritten")
