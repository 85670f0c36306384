"""Complete message definitions in rosbag2's ``ros2msg`` encoding.

The type's own .msg text comes first; each type it depends on, recursively and once, follows
after a line of 80 '=' and a line ``MSG: <package>/msg/<Name>`` (rosbag2's
docs/message_definition_encoding.md). The .msg files are found through the ament index
(``share/<package>/msg/<Name>.msg``), where ROS 2 installs and the PyPI wheels both put them.
"""

from __future__ import annotations

import re
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

__all__ = ["MessageDefinitionError", "ros2msg_definition"]

SEPARATOR = "=" * 80
PRIMITIVES = frozenset(
    [
        "bool",
        "byte",
        "char",
        "float32",
        "float64",
        "int8",
        "uint8",
        "int16",
        "uint16",
        "int32",
        "uint32",
        "int64",
        "uint64",
        "string",
        "wstring",
    ]
)
_FIELD_TYPE = re.compile(r"^\s*([A-Za-z][\w/]*)")


class MessageDefinitionError(LookupError):
    """A message type whose .msg file cannot be found."""


def ros2msg_definition(type_name: str) -> str:
    """The complete definition of ``type_name`` (``package/msg/Name``)."""
    text = _msg_text(type_name)
    parts = [text]
    seen = {type_name}
    pending = _dependencies(type_name, text)
    while pending:
        dependency = pending.pop(0)
        if dependency in seen:
            continue
        seen.add(dependency)
        dependency_text = _msg_text(dependency)
        parts.append(f"{SEPARATOR}\nMSG: {dependency}\n{dependency_text}")
        pending += _dependencies(dependency, dependency_text)
    return "\n".join(part.rstrip("\n") for part in parts) + "\n"


def _msg_text(type_name: str) -> str:
    package, _, name = type_name.split("/")
    try:
        share = Path(get_package_share_directory(package))
    except (PackageNotFoundError, OSError) as error:  # OSError: no AMENT_PREFIX_PATH at all
        raise MessageDefinitionError(f"no package {package!r} for {type_name}: {error}") from error
    path = share / "msg" / f"{name}.msg"
    try:
        return path.read_text(encoding="utf-8")
    except OSError as error:
        raise MessageDefinitionError(f"no definition of {type_name} at {path}") from error


def _dependencies(type_name: str, text: str) -> list[str]:
    package = type_name.split("/", maxsplit=1)[0]
    found = []
    for line in text.splitlines():
        code = line.split("#", 1)[0]
        match = _FIELD_TYPE.match(code)
        if not match or "=" in code:  # blank, comment or constant
            continue
        base = re.split(r"[\[<]", match.group(1))[0]
        if base in PRIMITIVES:
            continue
        if base == "Header":
            found.append("std_msgs/msg/Header")
        elif "/" in base:
            dependency_package, name = base.split("/")[0], base.split("/")[-1]
            found.append(f"{dependency_package}/msg/{name}")
        else:
            found.append(f"{package}/msg/{base}")
    return found
