"""Command-line overrides.

    a.b.c=value   set a key the schema knows (value parsed as YAML: 3, 1.0e-4, [1,2], true, text);
                  a mapping value (train={steps: 5}) sets each key it names and keeps the others
    +a.b.c=value  the same, but only for a key the spec files do not set (fails if they do)
    group=choice  switch (or add) the `defaults:` entry of a group, e.g. schedule=ratio_128x

They apply left to right: a later one wins over an earlier one wherever both set a key
(`unifs.config.load`).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml

from unifs.errors import SpecError


@dataclass(frozen=True)
class Override:
    text: str  # as the user wrote it, for error messages
    key: tuple[str, ...]
    value: Any
    add: bool  # written with a leading '+'

    @property
    def source(self) -> str:
        return f"override {self.text}"


def parse_value(text: str) -> Any:
    if text == "":
        return ""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text  # e.g. an unquoted path with ':'; taken as a string


def parse_override(text: str) -> Override:
    key, sep, raw = text.partition("=")
    add = key.startswith("+")
    key = key.lstrip("+")
    parts = tuple(key.split("."))
    if not sep or not key or any(not p for p in parts):
        raise SpecError(f"override {text!r}: expected key=value, +key=value or group=choice")
    return Override(text=text, key=parts, value=parse_value(raw), add=add)


@dataclass(frozen=True)
class Switch:
    """`group=choice`: switch (or add) a `defaults:` entry."""

    text: str
    group: str
    choice: str

    @property
    def source(self) -> str:
        return f"override {self.text}"


def parse_overrides(texts: list[str], groups: list[str]) -> list[Override | Switch]:
    """The command line's overrides in their order: group switches (`group=choice`) and key overrides."""
    items: list[Override | Switch] = []
    for text in texts:
        ov = parse_override(text)
        if len(ov.key) == 1 and not ov.add and not isinstance(ov.value, dict):
            if ov.key[0] not in groups:
                raise SpecError(
                    f"override {text!r}: '{ov.key[0]}' is not a group (groups: {', '.join(groups)}); "
                    f"to set a key write {ov.key[0]}.FIELD=value"
                )
            items.append(Switch(text, ov.key[0], str(ov.value)))
        else:
            items.append(ov)
    return items
