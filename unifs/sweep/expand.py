"""Sweep files and their expansion into rows.

    base: experiments/unifs.yaml          # the experiment every row starts from
    overrides: [eval.episodes=50]         # applied to every row
    grid:                                 # crossed: every combination of the axes' values
      row: {baseline: [components.fsa=false, ...], UniFS: []}
      task: {lift: task=lift, stack: task=stack}
    zip: {}                               # paired: the i-th value of every axis together
    exclude: [{task: stack, row: +FSA}]   # drop the combinations that match every pair of an entry
    launcher: {kind: local, jobs: 1, slurm: {partition: gpu, time_min: 240, gpus_per_node: 1}}

A value is an override string or a list of them. `eval.*` overrides only change evaluation, so rows
that differ only in them share one trained run (the training hash decides). A value's `base=FILE` entry
makes its rows start from that experiment instead of the file's base (`lift_colors:
[base=experiments/unifs_lift_colors_grasp_w01_phase.yaml]`: a column trained with its own recipe); at
most one per row. Overrides given on the command line (`python -m unifs.sweep sweeps/NAME.yaml
eval.seed=110000`) apply to every row, last.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unifs.config.compose import display, load_yaml
from unifs.errors import SpecError

KEYS = {"name", "base", "overrides", "grid", "zip", "exclude", "launcher", "description"}


@dataclass(frozen=True)
class Row:
    label: str  # e.g. "UniFS/lift"
    axes: dict[str, str]  # axis -> value label
    overrides: tuple[str, ...]
    experiment: Path  # the experiment file the row starts from: the sweep's `base` unless an axis value names one
    train_label: str = ""  # the labels of the axes that change training (freq_ratio's: none, so the experiment file's name)

    @property
    def train_overrides(self) -> tuple[str, ...]:
        return tuple(o for o in self.overrides if not is_eval_override(o))


@dataclass
class Sweep:
    name: str
    path: Path
    experiment: Path  # the sweep file's `base`: the experiment file every row starts from by default
    overrides: list[str]
    rows: list[Row]
    launcher: dict[str, Any] = field(default_factory=dict)


def is_eval_override(text: str) -> bool:
    return text.lstrip("+").startswith("eval.")


def as_overrides(value: Any, where: str) -> list[str]:
    values = [value] if isinstance(value, str) else value
    if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
        raise SpecError(f"{where}: expected an override string or a list of them, got {value!r}")
    return values


def read_axes(data: Any, where: str) -> list[tuple[str, list[tuple[str, list[str]]]]]:
    if data is None:
        return []
    if not isinstance(data, dict):
        raise SpecError(f"{where}: expected a mapping of axis name -> {{value label: overrides}}")
    axes = []
    for axis, values in data.items():
        if not isinstance(values, dict) or not values:
            raise SpecError(f"{where}.{axis}: expected a non-empty mapping of value label -> overrides")
        axes.append((axis, [(str(lbl), as_overrides(ov, f"{where}.{axis}.{lbl}")) for lbl, ov in values.items()]))
    return axes


def combine(grid, zipped, where: str) -> list[list[tuple[str, str, list[str]]]]:
    """Each row as a list of (axis, value label, overrides)."""
    grid_rows = list(itertools.product(*[[(a, lbl, ov) for lbl, ov in vals] for a, vals in grid])) or [()]
    lengths = {len(vals) for _, vals in zipped}
    if len(lengths) > 1:
        raise SpecError(f"{where}: zip axes must have the same number of values, got {sorted(lengths)}")
    zip_rows = list(zip(*[[(a, lbl, ov) for lbl, ov in vals] for a, vals in zipped])) or [()]
    return [list(g) + list(z) for g in grid_rows for z in zip_rows]


def experiment_file(text: str, where: str) -> Path:
    path = Path(text)
    if not path.is_file():
        raise SpecError(f"{where}: base {text} does not exist")
    return path


def row_experiment(combo: list[tuple[str, str, list[str]]], default: Path, where: str) -> tuple[Path, list[str]]:
    """The row's experiment (a `base=FILE` entry of one of its axis values, else `default`) and its
    other overrides."""
    named = [(f"{axis}.{lbl}", o.removeprefix("base=")) for axis, lbl, ov in combo for o in ov if o.startswith("base=")]
    overrides = [o for _, _, ov in combo for o in ov if not o.startswith("base=")]
    if not named:
        return default, overrides
    if len(named) > 1:
        raise SpecError(f"{where}: {' and '.join(n for n, _ in named)} both set base=; a row starts from one experiment")
    ((value, text),) = named
    return experiment_file(text, f"{where}: {value}"), overrides


def read_exclude(data: Any, axes: list[tuple[str, list[tuple[str, list[str]]]]], where: str) -> list[dict[str, str]]:
    """`exclude`: a list of {axis: value label} mappings, each naming axes and labels that exist."""
    if data is None:
        return []
    if not isinstance(data, list) or not all(isinstance(e, dict) and e for e in data):
        raise SpecError(f"{where}: expected a list of non-empty mappings {{axis: value label}}")
    labels = {axis: {lbl for lbl, _ in vals} for axis, vals in axes}
    for entry in data:
        for axis, lbl in entry.items():
            if axis not in labels:
                raise SpecError(f"{where}: {entry} names the axis {axis!r}; axes: {', '.join(labels)}")
            if str(lbl) not in labels[axis]:
                raise SpecError(f"{where}: {entry} names {axis}={lbl!r}; its values: {', '.join(sorted(labels[axis]))}")
    return [{axis: str(lbl) for axis, lbl in entry.items()} for entry in data]


def excluded(combo: list[tuple[str, str, list[str]]], exclude: list[dict[str, str]]) -> bool:
    chosen = {axis: lbl for axis, lbl, _ in combo}
    return any(all(chosen.get(axis) == lbl for axis, lbl in entry.items()) for entry in exclude)


def load_sweep(path: str | Path, extra: list[str] | tuple[str, ...] = ()) -> Sweep:
    """The sweep file's rows; `extra` (command-line overrides) go after each row's own, so they win."""
    path = Path(path)
    data = load_yaml(path)
    where = display(path)
    unknown = set(data) - KEYS
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {sorted(unknown)}; valid keys: {sorted(KEYS)}")
    if "base" not in data:
        raise SpecError(f"{where}: 'base' (the experiment file every row starts from) is required")
    experiment = experiment_file(str(data["base"]), where)
    overrides = as_overrides(data.get("overrides") or [], f"{where}: overrides")
    extra = as_overrides(list(extra), "command-line overrides")
    grid, zipped = read_axes(data.get("grid"), f"{where}: grid"), read_axes(data.get("zip"), f"{where}: zip")
    exclude = read_exclude(data.get("exclude"), grid + zipped, f"{where}: exclude")
    rows = []
    for combo in combine(grid, zipped, where):
        if excluded(combo, exclude):
            continue
        label = "/".join(lbl for _, lbl, _ in combo) or "base"
        row_experiment_path, combo_ov = row_experiment(combo, experiment, where)
        row_ov = tuple(overrides) + tuple(combo_ov) + tuple(extra)
        train_label = "/".join(lbl for _, lbl, ov in combo if not all(map(is_eval_override, ov))) or experiment.stem
        rows.append(Row(label=label, axes={a: lbl for a, lbl, _ in combo}, overrides=row_ov,
                        experiment=row_experiment_path, train_label=train_label))
    if len({r.label for r in rows}) != len(rows):
        raise SpecError(f"{where}: row labels are not unique; give axis values distinct labels")
    return Sweep(name=data.get("name") or path.stem, path=path, experiment=experiment, overrides=overrides + extra, rows=rows,
                 launcher=data.get("launcher") or {})
