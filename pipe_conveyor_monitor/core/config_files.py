"""Reading the files a person writes (parameters files, scenarios, rig configurations, tare
files, CSV tables) so that no file can crash, hang or fool the suite.

Every file is read only when it is a regular file (a FIFO would block the open for good, a
device such as /dev/zero would never end) and no larger than its limit (:data:`MAX_BYTES`,
1 MiB: the largest shipped configuration is 4 kB). YAML is read with PyYAML's safe loader
and these rules, each a :class:`ConfigFileError` naming the file and, for YAML, the line:

- nesting deeper than :data:`MAX_DEPTH` levels (PyYAML's composer recurses, and a file 3000
  levels deep ends in RecursionError);
- aliases (one line of them can stand for a billion values);
- a key given twice in one mapping (PyYAML keeps the last one silently: an ``absolute_limit:
  1e6`` further down would switch the limit off);
- a string holding a NUL (rcl cuts the string there) and the tags ROS's own parser reads
  otherwise (``!!binary``, ``!!set``, ``!!omap``, ``!!pairs``, ``!!timestamp``).
"""

from __future__ import annotations

import os
import re
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from yaml.nodes import MappingNode, Node, ScalarNode

__all__ = [
    "MAX_BYTES",
    "MAX_DEPTH",
    "ConfigFileError",
    "StrictLoader",
    "check_regular",
    "flattened",
    "load_yaml",
    "read_text",
]

MAX_BYTES = 1024 * 1024
MAX_DEPTH = 32
REFUSED_TAGS = ("binary", "set", "omap", "pairs", "timestamp")


class ConfigFileError(ValueError):
    """A file the suite cannot use; the message names the file and the reason."""


def check_regular(path: Path, *, max_bytes: int) -> None:
    """``path`` is a regular file (a symlink to one is followed) of at most ``max_bytes``.

    Raises:
        ConfigFileError: missing, not a regular file, or too large.
    """
    try:
        status = path.stat()
    except OSError as error:
        raise ConfigFileError(f"{path}: cannot read: {error.strerror}") from None
    if not stat.S_ISREG(status.st_mode):
        raise ConfigFileError(f"{path}: not a regular file")
    if status.st_size > max_bytes:
        raise ConfigFileError(f"{path}: {status.st_size} bytes, over the {max_bytes} allowed")


def read_text(path: Path | str, *, max_bytes: int = MAX_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` (a symlink to one is followed).

    Raises:
        ConfigFileError: missing, unreadable, not a regular file, over ``max_bytes``, not
            UTF-8.
    """
    path = Path(path)
    check_regular(path, max_bytes=max_bytes)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
        with os.fdopen(fd, "rb") as stream:
            data = stream.read(max_bytes + 1)
    except OSError as error:
        raise ConfigFileError(f"{path}: cannot read: {error.strerror}") from None
    if len(data) > max_bytes:  # it grew meanwhile
        raise ConfigFileError(f"{path}: over the {max_bytes} bytes allowed")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise ConfigFileError(f"{path}: not UTF-8 text (byte {error.start})") from None


class StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader with the rules of this module."""

    def compose_node(self, parent: Node | None, index: int) -> Node | None:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark  # type: ignore[no-untyped-call]
            raise yaml.composer.ComposerError(None, None, "aliases are not accepted", mark)
        self._depth = getattr(self, "_depth", 0) + 1
        try:
            if self._depth > MAX_DEPTH:
                mark = self.peek_event().start_mark  # type: ignore[no-untyped-call]
                raise yaml.composer.ComposerError(
                    None, None, f"nested deeper than {MAX_DEPTH} levels", mark
                )
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        return node

    def construct_mapping(self, node: MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[object] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                repeated = key in seen
            except TypeError:  # an unhashable key; the base class says so
                break
            if repeated:
                raise yaml.constructor.ConstructorError(
                    None, None, f"the key {_shown(key)} is given twice", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_str(self, node: ScalarNode) -> str:
        value = super().construct_yaml_str(node)
        if "\x00" in value:
            raise yaml.constructor.ConstructorError(
                None, None, "a string holding a NUL character", node.start_mark
            )
        return value


def _refuse_tag(loader: StrictLoader, node: Node) -> None:
    raise yaml.constructor.ConstructorError(
        None, None, f"the tag {node.tag} is not accepted", node.start_mark
    )


for _tag in REFUSED_TAGS:
    StrictLoader.add_constructor(f"tag:yaml.org,2002:{_tag}", _refuse_tag)
StrictLoader.add_constructor("tag:yaml.org,2002:str", StrictLoader.construct_yaml_str)
# a date is text to rcl: keep it text (no implicit timestamps)
StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if not tag.endswith(":timestamp")]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
# 1e-3 and 1.98e9 are numbers, as YAML 1.2 and rcl's parameter parser read them (PyYAML's
# YAML 1.1 wants 1.0e-3 and 1.98e+9, and would take them for text): in every file alike
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"^[-+]?(?:[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?|\.[0-9_]+(?:[eE][-+]?[0-9]+)?"
        r"|[0-9][0-9_]*[eE][-+]?[0-9]+|\.inf|\.Inf|\.INF|\.nan|\.NaN|\.NAN)$"
    ),
    list("-+0123456789."),
)


def _shown(value: object) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def load_yaml(
    path: Path | str, *, loader: type[StrictLoader] = StrictLoader, max_bytes: int = MAX_BYTES
) -> object:
    """The YAML document in ``path``, read by the rules of this module.

    Raises:
        ConfigFileError: the file cannot be read or breaks a rule (line and column named).
    """
    text = read_text(path, max_bytes=max_bytes)
    try:
        return yaml.load(text, Loader=loader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark
        place = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        raise ConfigFileError(f"{path}: {place}{error.problem or error}") from None
    except yaml.YAMLError as error:
        raise ConfigFileError(f"{path}: not valid YAML: {error}") from None


def flattened(tree: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """ROS parameter names of a nested ros__parameters mapping (``modbus: {host: ..}`` is
    ``modbus.host``).
    """
    names: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, Mapping):
            names |= flattened(value, f"{prefix}{key}.")
        else:
            names[f"{prefix}{key}"] = value
    return names
