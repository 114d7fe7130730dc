"""Compose a spec file: `defaults:` group files in order, then the file's own keys, then overrides.

A spec may name another experiment file it builds on (`base: other.yaml`, looked up beside the
spec, then in the package's experiments/). The chain composes as one file: the bases' `defaults:`
entries first, each later file's entries switching a group in place or adding one, then every
file's own keys, the base's first.

Mappings merge deeply; any other value (lists included) replaces. Every leaf remembers which
file or override set it (`Provenance`), so errors and `--explain` can name the source.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from unifs.errors import SpecError

PACKAGE_EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
Key = tuple[str, ...]


@dataclass
class Provenance:
    """Which source set each leaf, and in which order (later wins)."""

    sources: dict[Key, tuple[str, int]] = field(default_factory=dict)
    counter: int = 0

    def record(self, key: Key, source: str) -> None:
        self.forget(key)
        self.counter += 1
        self.sources[key] = (source, self.counter)

    def forget(self, key: Key) -> None:
        """A replaced subtree forgets where its old leaves came from."""
        for k in [k for k in self.sources if k[: len(key)] == key]:
            del self.sources[k]

    def source_of(self, key: Key) -> str:
        """The source of `key`, or of the first leaf below it, or of its closest parent."""
        if key in self.sources:
            return self.sources[key][0]
        below = [s for k, s in self.sources.items() if k[: len(key)] == key]
        if below:
            return min(below, key=lambda s: s[1])[0]
        for n in range(len(key) - 1, 0, -1):
            if key[:n] in self.sources:
                return self.sources[key[:n]][0]
        return "schema default"

    def order_of(self, key: Key) -> int:
        return self.sources.get(key, ("", 0))[1]


def display(path: Path) -> str:
    """A path relative to the working directory when it lies below it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def load_yaml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise SpecError(f"{display(path)}: no such spec file")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise SpecError(f"{display(path)}: invalid YAML: {err}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise SpecError(f"{display(path)}: a spec must be a mapping of sections, got {type(data).__name__}")
    return data


def merge(into: dict, over: dict, prov: Provenance, source: str, prefix: Key = ()) -> None:
    """Deep-merge `over` into `into` in place, recording `source` for every leaf it sets."""
    for k, v in over.items():
        if not isinstance(k, str):
            raise SpecError(f"{source}: key {k!r} at {'.'.join(prefix) or 'top level'} must be a string")
        key = prefix + (k,)
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            merge(into[k], v, prov, source, key)
        elif isinstance(v, dict):
            into[k] = {}
            if v:
                prov.forget(key)  # its leaves record the source; the unset ones keep "schema default"
            else:
                prov.record(key, source)
            merge(into[k], v, prov, source, key)
        else:
            into[k] = v
            prov.record(key, source)


def group_dirs(spec_dir: Path) -> list[Path]:
    """Where `group/choice.yaml` files are looked up: beside the spec, then the package's experiments/."""
    dirs = [spec_dir]
    if PACKAGE_EXPERIMENTS.is_dir() and PACKAGE_EXPERIMENTS.resolve() != spec_dir.resolve():
        dirs.append(PACKAGE_EXPERIMENTS)
    return dirs


def find_file(spec_dir: Path, relative: str) -> Path | None:
    """The first of group_dirs() that holds `relative` as a file, or None."""
    return next((d / relative for d in group_dirs(spec_dir) if (d / relative).is_file()), None)


def available_experiments(spec_dir: Path) -> list[str]:
    return sorted({p.name for d in group_dirs(spec_dir) for p in d.glob("*.yaml")})


def available_choices(group: str, spec_dir: Path) -> list[str]:
    return sorted({p.stem for d in group_dirs(spec_dir) for p in (d / group).glob("*.yaml")})


def available_groups(spec_dir: Path) -> list[str]:
    return sorted({p.name for d in group_dirs(spec_dir) for p in d.iterdir() if p.is_dir() and any(p.glob("*.yaml"))})


def is_plain_name(text: str) -> bool:
    """A file name without a directory part: what a group or a choice must be."""
    return bool(text) and "/" not in text and "\\" not in text and not text.startswith(".")


def group_file(group: str, choice: Any, spec_dir: Path, where: str) -> Path:
    if not isinstance(choice, str) or not choice:
        raise SpecError(f"{where}: choice for group '{group}' must be a name, got {choice!r}")
    if not is_plain_name(group):
        raise SpecError(f"{where}: group {group!r} must be the name of a folder beside the spec, not a path; "
                        f"groups are: {', '.join(available_groups(spec_dir))}")
    if not is_plain_name(choice):
        raise SpecError(f"{where}: choice {choice!r} of group '{group}' must name a file inside {group}/, not a path; "
                        f"choices are: {', '.join(available_choices(group, spec_dir))}")
    path = find_file(spec_dir, f"{group}/{choice}.yaml")
    if path is not None:
        return path
    if not available_choices(group, spec_dir):
        raise SpecError(f"{where}: unknown group '{group}'; groups are: {', '.join(available_groups(spec_dir))}")
    raise SpecError(
        f"{where}: no choice '{choice}' in group '{group}'; choices are: {', '.join(available_choices(group, spec_dir))}"
    )


def read_defaults(data: dict, path: Path) -> list[tuple[str, str]]:
    entries = data.pop("defaults", []) or []
    if not isinstance(entries, list):
        raise SpecError(f"{display(path)}: 'defaults' must be a list of 'group: choice' entries")
    out: list[tuple[str, str]] = []
    for i, entry in enumerate(entries):
        if not (isinstance(entry, dict) and len(entry) == 1):
            raise SpecError(f"{display(path)}: defaults[{i}] must be one 'group: choice' mapping, got {entry!r}")
        (group, choice), = entry.items()
        earlier = [c for g, c in out if g == group]
        if earlier:
            raise SpecError(f"{display(path)}: defaults lists group '{group}' twice ({earlier[0]!r} and {choice!r}); "
                            "a group takes one choice: keep one entry, and put other keys in the file itself")
        out.append((group, choice))
    return out


def read_base(data: dict, path: Path) -> Path | None:
    """The experiment file a spec builds on: a name looked up beside it, then in the package's experiments/."""
    base = data.pop("base", None)
    if base is None:
        return None
    if not (isinstance(base, str) and base.endswith(".yaml") and is_plain_name(base)):
        raise SpecError(f"{display(path)}: 'base' must name an experiment file, like 'unifs.yaml' (no folder); got {base!r}")
    found = find_file(path.parent, base)
    if found is None:
        raise SpecError(f"{display(path)}: base {base!r} does not exist; "
                        f"experiment files: {', '.join(available_experiments(path.parent))}")
    return found


def spec_chain(path: Path) -> list[tuple[Path, dict]]:
    """(path, data) of a spec and the files it builds on (`base:`), the first base first."""
    chain: list[tuple[Path, dict]] = []
    current: Path | None = path
    while current is not None:
        if any(current.resolve() == p.resolve() for p, _ in chain):
            names = " -> ".join(display(p) for p, _ in chain + [(current, {})])
            raise SpecError(f"{display(path)}: 'base' files form a cycle: {names}")
        data = load_yaml(current)
        nxt = read_base(data, current)
        chain.append((current, data))
        current = nxt
    return chain[::-1]


def chain_defaults(chain: list[tuple[Path, dict]]) -> dict[str, str]:
    """The group choices of a chain: a later file's entry switches a group in place or adds it."""
    defaults: dict[str, str] = {}
    for path, data in chain:
        defaults.update(read_defaults(data, path))
    return defaults


def compose(path: Path, group_overrides: dict[str, str]) -> tuple[dict, Provenance]:
    """The composed (unvalidated) tree of a spec file, with group choices switched or added."""
    chain = spec_chain(path)
    defaults = chain_defaults(chain)
    switched = {g: c for g, c in group_overrides.items() if g in defaults}
    added = {g: c for g, c in group_overrides.items() if g not in defaults}
    tree: dict = {}
    prov = Provenance()
    for group, choice in {**defaults, **switched}.items():  # a switch keeps the entry's place
        merge_group(tree, prov, group, choice, path, f"override {group}={choice}" if group in switched else None)
    for spec_path, data in chain:
        merge(tree, data, prov, display(spec_path))
    for group, choice in added.items():  # a group the spec does not list acts like an override
        merge_group(tree, prov, group, choice, path, f"override {group}={choice}")
    return tree, prov


def read_group(group: str, choice: str, path: Path, override: str | None) -> tuple[Path, dict]:
    gpath = group_file(group, choice, path.parent, override or f"{display(path)}: defaults")
    gdata = load_yaml(gpath)
    if "defaults" in gdata:
        raise SpecError(f"{display(gpath)}: group files cannot have their own 'defaults'")
    return gpath, gdata


def merge_group(tree: dict, prov: Provenance, group: str, choice: str, path: Path, override: str | None) -> None:
    gpath, gdata = read_group(group, choice, path, override)
    merge(tree, gdata, prov, display(gpath))


def leaves(tree: dict, prefix: Key = ()) -> list[tuple[Key, Any]]:
    """(key, value) of every leaf of a nested mapping; an empty mapping is a leaf."""
    out: list[tuple[Key, Any]] = []
    for k, v in tree.items():
        if isinstance(v, dict) and v:
            out.extend(leaves(v, prefix + (str(k),)))
        else:
            out.append((prefix + (str(k),), v))
    return out
