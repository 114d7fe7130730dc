"""load_spec(): compose, override, type-check, validate. The single entry point of the spec system."""
from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any, Iterable

import yaml

from unifs.errors import SpecError

from .compose import Key, Provenance, available_groups, compose, display, group_dirs, leaves, load_yaml, read_group
from .fields import field_doc
from .overrides import Override, Switch, parse_overrides
from .schema import Spec
from .typed import build, field_type, schema_fields


def resolve_spec_path(arg: str | os.PathLike) -> Path:
    """A spec file, a run directory (its config.yaml), or a bare name from experiments/."""
    path = Path(arg)
    if path.is_dir() and (path / "config.yaml").is_file():
        return path / "config.yaml"
    if path.is_file():
        return path
    for d in group_dirs(Path("experiments")):
        named = d / f"{arg}.yaml"
        if named.is_file():
            return named
    raise SpecError(f"{arg}: no such spec file or run directory (expected a .yaml file, e.g. experiments/unifs.yaml)")


def apply_override(tree: dict, prov: Provenance, ov: Override) -> None:
    """Set one key. A mapping value for a section (`train={steps: 5}`) sets each key it names, as a
    file's mapping merges: the keys it does not name keep their values."""
    if isinstance(ov.value, dict) and ov.value and dataclasses.is_dataclass(field_type(Spec, ov.key, prov)):
        for key, value in leaves(ov.value):
            apply_override(tree, prov, Override(ov.text, ov.key + key, value, ov.add))
        return
    node: Any = tree
    for part in ov.key[:-1]:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    if ov.add and ov.key[-1] in node:
        raise SpecError(
            f"{ov.source}: '+' adds a key the spec does not set, but {prov.source_of(ov.key)} already sets "
            f"'{'.'.join(ov.key)}'; write {ov.text.lstrip('+')} to change it"
        )
    node[ov.key[-1]] = ov.value
    prov.record(ov.key, ov.source)
    field_type(Spec, ov.key, prov)  # unknown key -> error naming the override and the closest key


def named_schedule(name: str, spec_dir: Path = Path("experiments")) -> list[int]:
    """Intervals of experiments/schedule/NAME.yaml."""
    for d in group_dirs(spec_dir):
        path = d / "schedule" / f"{name}.yaml"
        if path.is_file():
            intervals = (load_yaml(path).get("schedule") or {}).get("intervals")
            if not isinstance(intervals, list):
                raise SpecError(f"{display(path)}: expected schedule.intervals to be a list")
            return intervals
    choices = sorted({p.stem for d in group_dirs(spec_dir) for p in (d / "schedule").glob("*.yaml")})
    raise SpecError(f"eval.schedule={name!r}: no such schedule; choices are: {', '.join(choices)}")


def later_elsewhere(prov: Provenance, a: Key, b: Key) -> bool:
    """True when `a` was set after `b`, by a different source."""
    return prov.order_of(a) > prov.order_of(b) and prov.source_of(a) != prov.source_of(b)


def link_schedule_labels(spec: Spec, prov: Provenance, spec_dir: Path) -> None:
    if later_elsewhere(prov, ("schedule", "intervals"), ("schedule", "name")):
        spec.schedule.name = "custom"
    name = spec.eval.schedule
    if name in ("", "custom"):
        return
    if later_elsewhere(prov, ("eval", "intervals"), ("eval", "schedule")):
        spec.eval.schedule = "custom"
    else:
        spec.eval.intervals = named_schedule(name, spec_dir)


def reapply_switch(tree: dict, prov: Provenance, sw: Switch, path: Path) -> None:
    """At its place on the command line, a group switch wins over the key overrides before it: every
    key its group file sets takes the group file's value again, and is recorded as set here (so
    `schedule.name` and `schedule.intervals` stay one pair). Keys the spec file itself sets stay
    on top of the group file, as in `defaults:`."""
    gpath, gdata = read_group(sw.group, sw.choice, path, sw.source)
    for key, value in leaves(gdata):
        if prov.source_of(key) == display(gpath) or prov.source_of(key).startswith("override "):
            node = tree
            for part in key[:-1]:
                node = node.setdefault(part, {})
            node[key[-1]] = value
            prov.record(key, f"{sw.source} ({display(gpath)})")


# keys renamed since runs were saved with them: a run directory's config.yaml keeps loading
RENAMED = {("train", "gpus"): ("train", "processes")}


def rename_saved_keys(tree: dict) -> None:
    for (old_section, old), (new_section, new) in RENAMED.items():
        part = tree.get(old_section)
        if isinstance(part, dict) and old in part:
            tree.setdefault(new_section, {}).setdefault(new, part.pop(old))


def is_saved_run(path: Path) -> bool:
    """The spec is a run directory's config.yaml (resolve_spec_path), not an experiment file."""
    return path.name == "config.yaml"


def load_with_provenance(arg: str | os.PathLike, overrides: Iterable[str] = ()) -> tuple[Spec, Provenance, Path]:
    """Compose a spec file, then apply the overrides left to right (the last one wins)."""
    path = resolve_spec_path(arg)
    items = parse_overrides(list(overrides), available_groups(path.parent))
    last_switch = {item.group: item for item in items if isinstance(item, Switch)}  # the last choice of a group
    tree, prov = compose(path, {g: sw.choice for g, sw in last_switch.items()})
    if is_saved_run(path):
        rename_saved_keys(tree)
    for item in items:
        if isinstance(item, Override):
            apply_override(tree, prov, item)
        elif last_switch[item.group] is item:
            reapply_switch(tree, prov, item, path)
    spec = build(Spec, tree, prov)
    link_schedule_labels(spec, prov, path.parent)
    spec.apply_debug()
    try:
        spec.validate()
    except SpecError as err:
        where = prov.source_of(tuple(err.key.split("."))) if err.key else display(path)
        raise SpecError(f"{where}: {err}", err.key) from None
    if not spec.run.name:
        spec.run.name = path.parent.name if is_saved_run(path) else path.stem
    if is_saved_run(path) and not prov.source_of(("run", "dir")).startswith("override "):
        spec.run.dir = str(path.parent)  # a run directory is where it lies now, even if it was moved
    return spec, prov, path


def load_spec(arg: str | os.PathLike, overrides: Iterable[str] = ()) -> Spec:
    return load_with_provenance(arg, overrides)[0]


def spec_to_dict(spec: Spec) -> dict[str, Any]:
    return dataclasses.asdict(spec)


def dump_spec(spec: Spec) -> str:
    return yaml.safe_dump(spec_to_dict(spec), sort_keys=False, default_flow_style=None, width=120)


def explain_spec(spec: Spec, prov: Provenance) -> str:
    """One line per leaf: key, value, the file or override that set it, and the field's doc."""
    lines: list[str] = []

    def walk(obj: Any, prefix: Key) -> None:
        for name, (f, _) in schema_fields(type(obj)).items():
            value, key = getattr(obj, name), prefix + (name,)
            if dataclasses.is_dataclass(value):
                walk(value, key)
                continue
            source = prov.source_of(key)
            lines.append(f"{'.'.join(key)} = {value!r}\n    set by: {source}\n    {field_doc(f)}")

    walk(spec, ())
    return "\n".join(lines)
