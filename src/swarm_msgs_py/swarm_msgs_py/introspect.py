"""Message classes by type name, and messages as plain data: what replay and echo need.

The venv has no ``rosidl_runtime_py`` (it comes with ros2cli, which the PyPI wheels leave out),
so its two helpers that the project needs are here: ``get_message`` (a type name to its Python
class) and a ``message_to_yaml`` for ``scripts/swarm topics --echo``, in the layout
``ros2 topic echo`` prints.
"""

from __future__ import annotations

import importlib
import json
import re
from typing import Any

import numpy as np
import yaml

_TYPE = re.compile(r"^([A-Za-z][A-Za-z0-9_]*)/(?:(msg)/)?([A-Za-z][A-Za-z0-9_]*)$")


def message_class(type_name: str) -> type:
    """The Python class of a message type, e.g. ``geometry_msgs/msg/PoseArray``.

    Raises:
        ValueError: a malformed name, or a package/type that is not installed.
    """
    match = _TYPE.match(type_name)
    if match is None:
        raise ValueError(f"not a message type name (pkg/msg/Type): {type_name!r}")
    package, name = match.group(1), match.group(3)
    try:
        module = importlib.import_module(f"{package}.msg")
        cls = getattr(module, name)
    except (ImportError, AttributeError):
        raise ValueError(f"message type {type_name} is not installed in this Python") from None
    return cls


def to_plain(message: Any) -> Any:
    """A message as nested dicts, lists and scalars, fields in their declared order."""
    if hasattr(message, "get_fields_and_field_types"):
        return {field: to_plain(getattr(message, field))
                for field in message.get_fields_and_field_types()}
    if isinstance(message, np.ndarray):
        return message.tolist()
    if isinstance(message, list | tuple):
        return [to_plain(item) for item in message]
    if isinstance(message, bytes):  # a ``byte`` field is bytes of length 1 in rclpy
        return message[0] if len(message) == 1 else list(message)
    return message


def _scalar(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        try:  # plain only if YAML reads it back as this very string ("180" would be a number)
            plain = "\n" not in value and yaml.safe_load(value) == value
        except yaml.YAMLError:
            plain = False
        if plain:
            return value
        if value.isprintable():
            return "'" + value.replace("'", "''") + "'"
        return json.dumps(value)  # newlines, control characters: a double-quoted YAML string
    return str(value)


def _lines(value: Any, indent: int) -> list[str]:
    pad = "  " * indent
    lines: list[str] = []
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, dict) or (isinstance(item, list) and item):
                lines.append(f"{pad}{key}:")
                lines += _lines(item, indent + 1 if isinstance(item, dict) else indent)
            elif isinstance(item, list):
                lines.append(f"{pad}{key}: []")
            else:
                lines.append(f"{pad}{key}: {_scalar(item)}")
        return lines
    for item in value:  # a non-empty list, as "- " items at the parent's indent
        if isinstance(item, dict | list):
            sub = _lines(item, indent + 1)
            lines.append(f"{pad}- {sub[0].lstrip()}" if sub else f"{pad}- {{}}")
            lines += sub[1:]
        else:
            lines.append(f"{pad}- {_scalar(item)}")
    return lines


def message_to_yaml(message: Any) -> str:
    """A message as block YAML, the way ``ros2 topic echo`` shows it (without the ``---``)."""
    return "\n".join(_lines(to_plain(message), 0))
