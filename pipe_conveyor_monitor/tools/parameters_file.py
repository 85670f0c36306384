"""ROS 2 parameters files of the suite's nodes (what ``--params-file`` reads).

A file written here is keyed ``/**/<node>`` so that it applies in any namespace.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import yaml

from pipe_conveyor_monitor.core.config_files import ConfigFileError, load_yaml
from pipe_conveyor_monitor.tools.errors import ToolInputError

__all__ = [
    "MODEL_NODE",
    "node_key",
    "read_node_parameters",
    "read_parameters_document",
    "section_key",
    "write_node_parameters",
    "write_parameters_document",
]

MODEL_NODE = "lateral_force_model"


def node_key(node: str) -> str:
    """The key of ``node``'s section in any namespace."""
    return f"/**/{node}"


def read_parameters_document(path: Path) -> dict[str, Any]:
    """A parameters file's sections by key.

    Raises:
        ToolInputError: unreadable or invalid YAML, or not a mapping.
    """
    try:
        document = load_yaml(path)
    except ConfigFileError as error:
        raise ToolInputError(str(error)) from None
    if not isinstance(document, dict):
        raise ToolInputError(f"{path}: not a parameters file (a mapping of node sections)")
    return document


def section_key(document: dict[str, Any], node: str) -> str | None:
    """The key of the section that applies to ``node`` (its last path element, or ``/**``)."""
    for key, section in document.items():
        applies = str(key).rsplit("/", 1)[-1] in (node, "**")
        if (
            applies
            and isinstance(section, dict)
            and isinstance(section.get("ros__parameters"), dict)
        ):
            return str(key)
    return None


def read_node_parameters(path: Path, node: str = MODEL_NODE) -> dict[str, Any]:
    """The ``ros__parameters`` of ``node`` in a parameters file.

    Accepts any key whose last path element is ``node``, or ``/**``.

    Raises:
        ToolInputError: unreadable or invalid YAML, or no section for the node.
    """
    document = read_parameters_document(path)
    key = section_key(document, node)
    if key is None:
        raise ToolInputError(f"{path}: no '{node}: ros__parameters:' section")
    parameters: dict[str, Any] = document[key]["ros__parameters"]
    return parameters


def write_node_parameters(
    path: Path, parameters: dict[str, Any], comment: str, node: str = MODEL_NODE
) -> None:
    """Write ``parameters`` as a parameters file for ``node``, ``comment`` on top.

    Raises:
        ToolInputError: the file cannot be written (a directory, under a file, no room).
    """
    write_parameters_document(path, {node_key(node): {"ros__parameters": parameters}}, comment)


def write_parameters_document(path: Path, document: dict[str, Any], comment: str) -> None:
    """Write ``document`` (node sections by key) as a parameters file, ``comment`` on top,
    whole or not at all: into a file beside it, renamed over it once on disk, so that an
    interrupted or failed write never leaves a plant's file cut short.

    Raises:
        ToolInputError: the file cannot be written (a directory, under a file, no room).
    """
    header = "".join(f"# {line}\n" for line in comment.splitlines())
    body = yaml.safe_dump(document, sort_keys=False)
    partial: Path | None = None
    try:
        with tempfile.NamedTemporaryFile(
            "w", encoding="utf-8", dir=path.parent, prefix=f".{path.name}.", delete=False
        ) as stream:
            partial = Path(stream.name)
            stream.write(header + body)
            stream.flush()
            os.fsync(stream.fileno())
        partial.replace(path)
    except OSError as error:
        if partial is not None:
            partial.unlink(missing_ok=True)
        raise ToolInputError(f"{path}: cannot write: {error.strerror}") from error
