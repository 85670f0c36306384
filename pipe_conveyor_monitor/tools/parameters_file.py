"""ROS 2 parameters files of the lateral_force_model node (what ``--params-file`` reads).

The file is keyed ``/**/lateral_force_model`` so that it applies in any namespace.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from pipe_conveyor_monitor.core.config_files import ConfigFileError, load_yaml
from pipe_conveyor_monitor.tools.errors import ToolInputError

__all__ = ["NODE_KEY", "read_node_parameters", "write_node_parameters"]

NODE_KEY = "/**/lateral_force_model"
_NODE_NAME = "lateral_force_model"


def read_node_parameters(path: Path) -> dict[str, Any]:
    """The ``ros__parameters`` of the lateral_force_model node in a parameters file.

    Accepts any key whose last path element is ``lateral_force_model``, or ``/**``.

    Raises:
        ToolInputError: unreadable or invalid YAML, or no section for the node.
    """
    try:
        document = load_yaml(path)
    except ConfigFileError as error:
        raise ToolInputError(str(error)) from None
    if isinstance(document, dict):
        for key, section in document.items():
            if str(key).rsplit("/", 1)[-1] in (_NODE_NAME, "**") and isinstance(section, dict):
                parameters = section.get("ros__parameters")
                if isinstance(parameters, dict):
                    return parameters
    raise ToolInputError(f"{path}: no 'lateral_force_model: ros__parameters:' section")


def write_node_parameters(path: Path, parameters: dict[str, Any], comment: str) -> None:
    """Write ``parameters`` as a parameters file for the node, ``comment`` on top.

    Raises:
        ToolInputError: the file cannot be written (a directory, under a file, no room).
    """
    header = "".join(f"# {line}\n" for line in comment.splitlines())
    body = yaml.safe_dump({NODE_KEY: {"ros__parameters": parameters}}, sort_keys=False)
    try:
        path.write_text(header + body, encoding="utf-8")
    except OSError as error:
        raise ToolInputError(f"{path}: cannot write: {error.strerror}") from error
