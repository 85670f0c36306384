"""The topic contract, msg_schemas/topics.yaml, as the nodes read it.

Found in the installed package's share/ (colcon) or, running from a checkout, next to the
package.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

__all__ = ["ContractTopic", "contract_path", "contract_topics"]

PACKAGE = "pipe_conveyor_monitor"


@dataclasses.dataclass(frozen=True)
class ContractTopic:
    """A topic's name (relative unless it starts with '/'), type and QoS profile name."""

    name: str
    type_name: str
    qos: str


def contract_path() -> Path:
    """msg_schemas/topics.yaml of the installed package (through the ament index, else in
    this interpreter's prefix: a venv run by systemd has no AMENT_PREFIX_PATH), else of this
    checkout.
    """
    try:
        share = Path(get_package_share_directory(PACKAGE))
    except (PackageNotFoundError, OSError):  # OSError: no AMENT_PREFIX_PATH at all
        installed = Path(sys.prefix) / "share" / PACKAGE
        share = installed if installed.is_dir() else Path(__file__).resolve().parents[2]
    return share / "msg_schemas" / "topics.yaml"


def contract_topics() -> list[ContractTopic]:
    """Every topic of the contract."""
    document = yaml.safe_load(contract_path().read_text(encoding="utf-8"))
    return [ContractTopic(t["name"], t["type"], t["qos"]) for t in document["topics"]]
