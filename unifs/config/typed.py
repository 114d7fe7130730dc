"""Turn a composed tree into schema dataclasses, strictly: unknown keys and wrong types are errors."""
from __future__ import annotations

import dataclasses
import difflib
import typing
from typing import Any

from unifs.errors import SpecError

from .compose import Key, Provenance


def schema_fields(cls: type) -> dict[str, tuple[dataclasses.Field, Any]]:
    hints = typing.get_type_hints(cls)
    return {f.name: (f, hints[f.name]) for f in dataclasses.fields(cls)}


def unknown_key_error(key: Key, valid: list[str], prov: Provenance) -> SpecError:
    name = ".".join(key)
    close = difflib.get_close_matches(key[-1], valid, n=1, cutoff=0.5)
    hint = f"; did you mean '{'.'.join(key[:-1] + (close[0],))}'?" if close else ""
    where = ".".join(key[:-1]) or "the top level"
    return SpecError(
        f"{prov.source_of(key)}: unknown key '{name}'{hint} (valid keys of {where}: {', '.join(valid)})"
    )


def type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is list:
        return f"list of {type_name(typing.get_args(tp)[0])}"
    if origin is dict:
        return "mapping"
    return getattr(tp, "__name__", str(tp))


def convert(value: Any, tp: Any, key: Key, prov: Provenance) -> Any:
    def wrong() -> SpecError:
        return SpecError(
            f"{prov.source_of(key)}: {'.'.join(key)}={value!r}: expected {type_name(tp)}, got {type(value).__name__}"
        )

    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise wrong()
        return build(tp, value, prov, key)
    origin = typing.get_origin(tp)
    if origin is list:
        if not isinstance(value, list):
            raise wrong()
        (item,) = typing.get_args(tp)
        return [convert(v, item, key + (str(i),), prov) for i, v in enumerate(value)]
    if tp is bool:
        if not isinstance(value, bool):
            raise wrong()
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise wrong()
        return value
    if tp is float:
        if isinstance(value, str):  # YAML 1.1 reads 1e-5 (no dot) as a string
            try:
                return float(value)
            except ValueError:
                raise wrong() from None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise wrong()
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise wrong()
        return value
    raise TypeError(f"schema type {tp!r} of {'.'.join(key)} is not supported")


def build(cls: type, data: dict, prov: Provenance, prefix: Key = ()) -> Any:
    fields = schema_fields(cls)
    for k in data:
        if k not in fields:
            raise unknown_key_error(prefix + (k,), list(fields), prov)
    kwargs = {name: convert(data[name], tp, prefix + (name,), prov) for name, (_, tp) in fields.items() if name in data}
    return cls(**kwargs)


def field_type(cls: type, key: Key, prov: Provenance) -> Any:
    """The schema type at `key`, or an unknown-key error naming the closest valid key."""
    tp: Any = cls
    for i, part in enumerate(key):
        if not dataclasses.is_dataclass(tp):
            raise SpecError(f"{prov.source_of(key)}: '{'.'.join(key[:i])}' is a value, not a section")
        fields = schema_fields(tp)
        if part not in fields:
            raise unknown_key_error(key[: i + 1], list(fields), prov)
        tp = fields[part][1]
    return tp
