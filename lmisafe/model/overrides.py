"""``--set PATH=VALUE`` overrides on a raw problem mapping, checked against the file's schema."""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from typing import Any

from lmisafe.errors import InputError, describe
from lmisafe.model.problem import SCHEMA

__all__ = ["apply_overrides", "set_path"]


def _digits(text: str) -> bool:
    """ASCII digits only (``str.isdigit`` also accepts '²' and other digits int() refuses)."""
    return text.isascii() and text.isdigit()


def _split_path(path: str) -> list[str | int]:
    def bad(expected: str, found: str) -> InputError:
        return InputError("", source="--set", field=path, expected=expected, found=found)

    parts: list[str | int] = []
    for piece in path.split("."):
        if not piece:
            raise bad("a dotted path like initial.h", repr(path))
        name, _, rest = piece.partition("[")
        if name:
            parts.append(int(name) if _digits(name) else name)
        while rest:
            idx, close, rest = rest.partition("]")
            if not close or not _digits(idx.strip()):
                raise bad("indices like u_max[0]", repr(piece))
            parts.append(int(idx))
            if rest.startswith("[") and len(rest) > 1:  # a further index: A[1][0]
                rest = rest[1:]
            elif rest:
                raise bad("indices like u_max[0]", repr(piece))
    return parts


def apply_overrides(data: Mapping[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """Apply ``PATH=VALUE`` overrides to a raw problem mapping (returns a new mapping).

    A path names a field of the schema (``initial.h``, ``solver.name``, ``design.margin``) or an
    existing list element (``saturation.u_max[1]``, ``system.vertices[0].A[1][0]``). A section
    that the file omits is created. An unknown path is an :class:`InputError`.
    """
    import yaml

    out = copy.deepcopy(dict(data))
    for item in overrides:
        if "=" not in item:
            raise InputError("", source="--set", expected="PATH=VALUE", found=repr(item))
        path, _, text = item.partition("=")
        path = path.strip()
        try:
            value = yaml.safe_load(text) if text.strip() else None
        except (yaml.YAMLError, ValueError, RecursionError):
            # ValueError: e.g. an integer of more than 4300 digits (int's conversion limit)
            shown = text if len(text) <= 40 else f"{text[:37]}... ({len(text)} characters)"
            raise InputError(
                "", source="--set", field=path, expected="a YAML scalar or list", found=repr(shown)
            ) from None
        set_path(out, path, value, source="--set")
    return out


def set_path(data: dict[str, Any], path: str, value: Any, source: str = "--set") -> None:
    """Set one dotted path in a raw problem mapping in place (validated against the schema)."""
    parts = _split_path(path)
    schema: Any = SCHEMA
    node: Any = data

    def fail(expected: str, found: str) -> InputError:
        return InputError("", source=source, field=path, expected=expected, found=found)

    for k, part in enumerate(parts):
        last = k == len(parts) - 1
        here = ".".join(str(p) for p in parts[: k + 1])
        if isinstance(part, int):
            if not isinstance(node, list) or not -len(node) <= part < len(node):
                raise fail(f"an existing list element at {here}", "no such element")
            if last:
                node[part] = value
                return
            node = node[part]
            schema = None
            continue
        if isinstance(schema, dict):
            if part not in schema:
                raise fail("one of " + ", ".join(sorted(schema)), repr(part))
            schema = schema[part]
        if not isinstance(node, dict):
            raise fail("a mapping at " + here, describe(node))
        if last:
            node[part] = value
            return
        if part not in node or node[part] is None:
            if not isinstance(schema, dict):
                raise fail(f"an existing field at {here}", "nothing")
            node[part] = {}
        node = node[part]
