"""Complete message definitions in the ``ros2msg`` encoding, exactly as rosbag2 writes them.

The type's own .msg text comes first; each type it depends on follows, depth first and once,
after a line of 80 '=' and a line ``MSG: <name>``, where the name is the dependency as its
field writes it (``std_msgs/Header``; a bare ``Vector3`` inside geometry_msgs is
``geometry_msgs/Vector3``), and each package's dependencies in sorted order
(rosbag2_cpp's ``LocalMessageDefinitionSource``: ``parse_msg_dependencies`` and
``delimiter``). Readers such as Foxglove's match those names exactly.

The .msg files are looked up through the ament index (``share/<package>/msg/<Name>.msg``),
else in this interpreter's prefix, where the PyPI wheels of ROS 2 install ``share/``.
"""

from __future__ import annotations

import re
import sys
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
    ]
)
# rosbag2's MSG_FIELD_TYPE_REGEX: a field type at the start of a line, an array suffix allowed
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
MAX_DEPTH = 50


class MessageDefinitionError(LookupError):
    """A message type whose .msg file cannot be found."""


def ros2msg_definition(type_name: str) -> str:
    """The complete definition of ``type_name`` (``package/msg/Name`` or ``package/Name``)."""
    seen: set[str] = set()

    def complete(name: str, depth: int) -> str:
        if depth <= 0:
            raise MessageDefinitionError(f"definitions nest too deep below {type_name}")
        package, text = _msg_text(name)
        result = text
        for dependency in sorted(_dependencies(text, package)):
            if dependency not in seen:
                seen.add(dependency)
                result += f"\n{SEPARATOR}\nMSG: {dependency}\n" + complete(dependency, depth - 1)
        return result

    return complete(type_name, MAX_DEPTH)


def _share(package: str) -> Path:
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, OSError):  # OSError: no AMENT_PREFIX_PATH at all
        return Path(sys.prefix) / "share" / package


def _msg_text(type_name: str) -> tuple[str, str]:
    parts = type_name.split("/")
    if len(parts) == 2:
        package, name = parts
    elif len(parts) == 3 and parts[1] == "msg":
        package, name = parts[0], parts[2]
    else:
        raise MessageDefinitionError(f"{type_name} is not a message type name")
    path = _share(package) / "msg" / f"{name}.msg"
    try:
        return package, path.read_text(encoding="utf-8")
    except OSError as error:
        raise MessageDefinitionError(f"no definition of {type_name} at {path}") from error


def _dependencies(text: str, package: str) -> set[str]:
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in PRIMITIVES:
            continue
        found.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return found
