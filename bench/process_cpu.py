"""CPU time of another process, read from /proc (Linux), for benchmarks of nodes run as
their own processes.
"""

from __future__ import annotations

import os
from pathlib import Path

TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def cpu_seconds(pid: int) -> float:
    """User plus system CPU time the process has used so far, s."""
    stat = Path(f"/proc/{pid}/stat").read_text(encoding="ascii")
    # the command name (field 2) may hold spaces; the fields after its ')' are plain
    fields = stat[stat.rindex(")") + 2 :].split()
    user, system = int(fields[11]), int(fields[12])  # utime and stime: fields 14 and 15
    return (user + system) / TICKS_PER_S
