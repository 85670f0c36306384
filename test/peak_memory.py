"""Run a command and write its peak resident memory (kB) to the file named first.

    python test/peak_memory.py PEAK_FILE COMMAND [ARGUMENT ...]

Exits with the command's status. The command is started from this small process, not from
the test's: Linux carries a parent's resident memory at fork into the child's peak (through
its exec), so a command forked from a 500 MB pytest would never show less.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path


def main() -> int:
    peak_file, *command = sys.argv[1:]
    process = subprocess.Popen(command)
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    Path(peak_file).write_text(str(usage.ru_maxrss), encoding="utf-8")
    return process.returncode if process.returncode >= 0 else 128 - process.returncode


if __name__ == "__main__":
    sys.exit(main())
