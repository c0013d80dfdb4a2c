"""Declaring a knob once, and reading the declarations back.

A knob is a field of a frozen config dataclass whose annotation carries its declaration:
`Annotated[float, knob("size of a floor cell", "m", gt=0.0, le=100.0)] = 1.0` gives the type,
the default, the bounds, the unit and the description in one place (pydantic validates the
dataclasses against them, `whsumo.config`). `knobs(root)` walks the declarations in order and
yields one `Knob` per key, which is what the CLI overrides, the JSON Schema, the docs' key table
and the `whsumo import` template are generated from. `input_error` turns pydantic's first
validation error into the one-line `InputError` (file, dotted key, reason) users see.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import types
import typing
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Annotated, Any, Literal, TypeGuard, cast

from pydantic import Field, ValidationError
from pydantic.fields import FieldInfo
from pydantic.json_schema import SkipJsonSchema
from pydantic_core import ErrorDetails, PydanticCustomError

from whsumo.errors import InputError


def knob(
    description: str,
    unit: str = "",
    *,
    option: str | None = None,
    **bounds: Any,
) -> Any:
    """A knob's declaration, to sit in its `Annotated` type: what it means, its unit, its
    bounds (`ge`, `gt`, `le`, `lt`, `min_length`) and, for knobs `whsumo run` takes as a flag,
    the flag's name (`option="max-steps"`). Numbers and booleans are declared with pydantic's
    strict types (StrictInt, StrictFloat, StrictBool): TOML's `true` is no number and `1` no
    boolean (an integer is still taken where a number is meant)."""
    extra: dict[str, Any] = {}
    if unit:
        extra["x-unit"] = unit
    if option:
        extra["x-option"] = f"--{option}"
    return Field(description=description, json_schema_extra=extra or None, **bounds)


def fail(reason: str) -> PydanticCustomError:
    """The error a validator of a knob raises; `reason` is what the user reads."""
    return PydanticCustomError("whsumo", "{reason}", {"reason": reason})


@dataclass(frozen=True)
class Knob:
    """One declared key: where it sits, its type, default, bounds, unit and meaning.

    `path` is the dotted key's parts ("layout", "cell_m"); `variant` the layout generator the
    key belongs to ("grid", "map"; "" elsewhere); `kind` the Python type (int, float, bool, str,
    tuple, dict, a Literal, a union); `optional` that None ("unset") is allowed.
    """

    path: tuple[str, ...]
    variant: str
    kind: Any
    default: Any
    info: FieldInfo
    optional: bool = False

    @property
    def key(self) -> str:
        return ".".join(self.path)

    @property
    def name(self) -> str:
        return self.path[-1]

    @property
    def description(self) -> str:
        return self.info.description or ""

    @property
    def extra(self) -> dict[str, Any]:
        extra = self.info.json_schema_extra
        return extra if isinstance(extra, dict) else {}

    @property
    def unit(self) -> str:
        return self.extra.get("x-unit", "")

    @property
    def option(self) -> str | None:
        """The `whsumo run` flag that sets this key, e.g. "--max-steps"."""
        return self.extra.get("x-option")

    @property
    def bounds(self) -> dict[str, Any]:
        """The declared bounds by name: ge, gt, le, lt."""
        out: dict[str, Any] = {}
        for item in self.info.metadata:  # annotated_types' Ge(ge=1), Le(le=100), ...
            for name in ("ge", "gt", "le", "lt"):
                if getattr(item, name, None) is not None:
                    out[name] = getattr(item, name)
        return out

    def range_text(self) -> str:
        """The bounds in words: ">= 1 and <= 100", "> 0.0 and <= 100.0" ("" when none)."""
        b = self.bounds
        parts = [f"{op} {b[name]}" for name, op in (("gt", ">"), ("ge", ">=")) if name in b]
        parts += [f"{op} {b[name]}" for name, op in (("lt", "<"), ("le", "<=")) if name in b]
        return " and ".join(parts)

    def type_text(self) -> str:
        """The type in a user's words: integer, number, boolean, string, one of ..., list."""
        return type_text(self.kind)


def type_text(kind: Any) -> str:
    """A type in a user's words (for the docs and error messages)."""
    origin = typing.get_origin(kind)
    if origin is Literal and len(typing.get_args(kind)) == 1:
        return f'"{typing.get_args(kind)[0]}"'
    if origin is Literal:
        return "one of " + ", ".join(f'"{v}"' for v in typing.get_args(kind))
    if origin in (typing.Union, types.UnionType):
        return " or ".join(type_text(a) for a in typing.get_args(kind) if a is not type(None))
    if origin is tuple or kind is tuple:
        args = [a for a in typing.get_args(kind) if a is not Ellipsis]
        inner = {type_text(_unwrap(a)[0]) for a in args}
        if inner == {"table"}:
            return "list of tables"
        return f"list of {' or '.join(sorted(inner))}s" if inner else "list"
    if origin is dict or kind is dict:
        return "table of strings"
    if dataclasses.is_dataclass(kind):
        return "table"
    return {int: "integer", float: "number", bool: "boolean", str: "string"}.get(kind, str(kind))


def _unwrap(hint: Any) -> tuple[Any, FieldInfo | None, bool]:
    """(type, its knob declaration, optional) of an annotation: strips `Annotated` and
    `X | None`."""
    info = None
    optional = False
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if type(None) in args and len(args) == 2:
            optional = True
            hint = next(a for a in args if a is not type(None))
    if typing.get_origin(hint) is Annotated:
        base, *metadata = typing.get_args(hint)
        infos = [m for m in metadata if isinstance(m, FieldInfo)]
        info = infos[0] if infos else None
        hint = base
    return hint, info, optional


def variants(hint: Any) -> dict[str, type] | None:
    """{tag: dataclass} of a tagged union (the layout generators), else None."""
    if typing.get_origin(hint) not in (typing.Union, types.UnionType):
        return None
    out: dict[str, type] = {}
    for arg in typing.get_args(hint):
        base, *metadata = typing.get_args(arg) if typing.get_origin(arg) is Annotated else (arg,)
        tags = [m.tag for m in metadata if hasattr(m, "tag")]
        if not tags or not _dataclass_type(base):
            return None
        out[tags[0]] = base
    return out


def _dataclass_type(hint: Any) -> TypeGuard[type]:
    """A dataclass itself (a type hint), not an instance of one."""
    return isinstance(hint, type) and dataclasses.is_dataclass(hint)


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls, include_extras=True)


def knobs(root: type, default: Any = None) -> list[Knob]:
    """Every declared key under the dataclass `root`, in declaration order; tables recurse
    (a table's keys take their defaults from the table's default, e.g. layout.robot.blocks)."""
    return list(_walk(root, root() if default is None else default, (), ""))


def tables(root: type) -> dict[tuple[str, tuple[str, ...]], str]:
    """{(variant, path): description} of every table under `root`, e.g. ("", ("layout", "robot")):
    "robot stations: ..." (the layout's variants under ("grid", ("layout",)) and so on)."""
    out: dict[tuple[str, tuple[str, ...]], str] = {}

    def walk(cls: type, prefix: tuple[str, ...], variant: str) -> None:
        for f in dataclasses.fields(cls):
            if _skipped(_hints(cls)[f.name]):
                continue
            hint, info, _ = _unwrap(_hints(cls)[f.name])
            description = info.description if info and info.description else ""
            tagged = variants(hint)
            path = (*prefix, f.name)
            if tagged is not None:
                for tag, member in tagged.items():
                    out[(tag, path)] = description
                    walk(member, path, tag)
            elif _dataclass_type(hint):
                out[(variant, path)] = description
                walk(hint, path, variant)

    walk(root, (), "")
    return out


# pydantic declares SkipJsonSchema to type checkers as an Annotated alias; at run time it is the
# marker class whose instance a skipped field's metadata holds.
_SKIP_MARKER = cast(type, SkipJsonSchema)


def _skipped(hint: Any) -> bool:
    """A field that is no knob: kept out of the JSON Schema (Scenario.source)."""
    metadata = typing.get_args(hint)[1:] if typing.get_origin(hint) is Annotated else ()
    return any(isinstance(m, _SKIP_MARKER) for m in metadata)


def _walk(cls: type, default: Any, prefix: tuple[str, ...], variant: str) -> Iterator[Knob]:
    for f in dataclasses.fields(cls):
        if _skipped(_hints(cls)[f.name]):
            continue
        hint, info, optional = _unwrap(_hints(cls)[f.name])
        value = getattr(default, f.name)
        tagged = variants(hint)
        if tagged is not None:
            for tag, member in tagged.items():
                start = value if isinstance(value, member) else member()
                yield from _walk(member, start, (*prefix, f.name), tag)
        elif _dataclass_type(hint):
            yield from _walk(hint, value, (*prefix, f.name), variant)
        else:
            yield Knob((*prefix, f.name), variant, hint, value, info or FieldInfo(), optional)


# The layout table's variants: its `generator` key picks one (the tag in pydantic's error
# locations, which the dotted key leaves out).
TAG_KEY = "generator"
TAGS = ("grid", "map")

# pydantic error type -> what the value must be (the first half of a type error's reason)
_MUST_BE = {
    "int_type": "an integer",
    "float_type": "a number",
    "string_type": "a string",
    "bool_type": "a boolean",
    "dataclass_type": "a table",
    "dict_type": "a table",
    "tuple_type": "a list",
    "list_type": "a list",
}
_BOUNDS = ("greater_than", "greater_than_equal", "less_than", "less_than_equal")


def input_error(exc: ValidationError, source: str, root: type) -> InputError:
    """The first of pydantic's errors as the one-line `InputError`: file, dotted key, reason."""
    error = exc.errors(include_url=False)[0]
    loc = tuple(error["loc"])
    if error["type"] == "union_tag_invalid":  # the table's tag key chose no known variant
        loc = (*loc, TAG_KEY)
    return InputError(source, dotted_key(loc), _reason(error, _declared(root, loc)))


def dotted_key(loc: tuple[str | int, ...]) -> str:
    """("tasks", "fixed", 0, "pickup") -> "tasks.fixed[0].pickup"; union tags are dropped."""
    key = ""
    for part in loc:
        if isinstance(part, int):
            key += f"[{part}]"
        elif part not in TAGS or key != "layout":
            key = f"{key}.{part}" if key else str(part)
    return key


def _declared(root: type, loc: tuple[str | int, ...]) -> Knob | None:
    """The declaration an error's location points at, found by following the types (None
    for an unknown key or a location that is no knob)."""
    hint: Any = root
    info: FieldInfo | None = None
    for part in loc:
        if isinstance(part, int):  # an element of a list: the element's type
            args = [a for a in typing.get_args(hint) if a is not Ellipsis]
            if not args:
                return None
            hint, info, _ = _unwrap(args[0])
            continue
        tagged = variants(hint)
        if tagged is not None and part in tagged:
            hint = tagged[part]
            continue
        if not _dataclass_type(hint) or part not in _hints(hint):
            return None
        hint, info, _ = _unwrap(_hints(hint)[part])
    if info is None:
        return None
    return Knob(tuple(p for p in loc if isinstance(p, str)), "", hint, None, info)


def _reason(error: ErrorDetails, declared: Knob | None) -> str:
    kind, value = error["type"], error.get("input")
    if kind == "missing":
        return "is required"
    if kind == "unexpected_keyword_argument":
        return "unknown key"
    if kind in _MUST_BE:
        got = "a boolean" if isinstance(value, bool) else type(value).__name__
        return f"must be {_MUST_BE[kind]}, got {got}"
    if kind == "finite_number":
        return f"must be a finite number, got {value}"
    if kind in _BOUNDS:
        if isinstance(value, float) and not math.isfinite(value):
            return f"must be a finite number, got {value}"
        words = declared.range_text() if declared else error["msg"].lower()
        integer = declared is not None and declared.kind is int
        return f"must be {'an integer ' if integer else ''}{words}, got {value}"
    if kind == "literal_error":
        return f"must be one of {error['ctx']['expected']}, got {value!r}"
    if kind == "union_tag_invalid":
        known = ", ".join(t.strip("'") for t in error["ctx"]["expected_tags"].split(", "))
        return f"unknown {TAG_KEY} {error['ctx']['tag']!r} (known: {known})"
    if kind == "string_too_short":
        return "must not be empty"
    if kind == "whsumo":
        return error["ctx"]["reason"]
    return error["msg"][0].lower() + error["msg"][1:]
