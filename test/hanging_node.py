"""A node process whose executor can be made to hang, run as the suite's nodes run
(``run_node``): once a file named ``hang`` appears in its working directory, its timer's
callback never returns; with a file ``hang_at_exit`` there, its ``destroy_node`` never
returns.

    python test/hanging_node.py
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from rclpy.node import Node

from pipe_conveyor_monitor.nodes.process import run_node


class HangingNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("hanging", **kwargs)
        self.create_timer(0.05, self._check)

    def _check(self) -> None:
        if Path("hang").exists():
            threading.Event().wait()  # the executor never turns again

    def destroy_node(self) -> None:
        if Path("hang_at_exit").exists():
            threading.Event().wait()  # as rclpy's destroy_when_not_in_use can
        super().destroy_node()


if __name__ == "__main__":
    raise SystemExit(run_node(HangingNode, "hanging"))
