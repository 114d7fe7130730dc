"""Loading result files (what unifs.evaluate and the sweep runner write), with clear errors.

Every loader raises InputError with one line that names the missing file and the command that
writes it; `cli` turns that into `error: ...` on stderr and exit status 2, without a traceback.
"""
from __future__ import annotations

import argparse

import csv
import io
import json
import sys
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from unifs.atomic import atomic_write_text
from unifs.results_schema import PER_TASK_PREFIX, REQUIRED_COLUMNS

EVALUATE = "`python -m unifs.evaluate RUN_DIR`"


def evaluate_cmd(eval_dir: Path) -> str:
    """How RUN_DIR/eval/<label>/ is (re)written, with the run and label filled in where known."""
    if eval_dir.parent.name == "eval":
        return f"`python -m unifs.evaluate {eval_dir.parent.parent} eval.label={eval_dir.name}`"
    return EVALUATE


def sweep_cmd(sweep_dir: Path) -> str:
    """How sweeps_out/NAME/ is written."""
    name = sweep_dir.name or "NAME"
    return f"`make sweep NAME={name}` (`python -m unifs.sweep sweeps/{name}.yaml`)"


class InputError(Exception):
    """A directory lacks what a command needs, or a file in it is not in the expected format."""


# The options of the analysis commands, one meaning each (as in unifs.sweep: --out is a directory):
OUT_HELP = "output directory (default: {}/analysis/)"
LABEL_HELP = "the evaluation RUN_DIR/eval/LABEL/"
EPISODE_HELP = "episode to draw; repeat for several (default: 0, the first)"


def sweep_dir_parser(prog: str, doc: str) -> argparse.ArgumentParser:
    """The command line of the commands that read a sweep's results.csv."""
    p = argparse.ArgumentParser(prog=prog, description=doc.split("\n\n")[1])
    p.add_argument("input", metavar="SWEEP_OUT_DIR", help="sweeps_out/NAME/ (holding results.csv)")
    p.add_argument("--out", metavar="DIR", help=OUT_HELP.format("SWEEP_OUT_DIR"))
    return p


def cli(main: Callable[[Sequence[str] | None], int]) -> None:
    """Run `main` as a command: InputError becomes a one-line message and exit status 2."""
    try:
        code = main(None)
    except InputError as e:
        print(f"error: {e}", file=sys.stderr)
        code = 2
    sys.exit(code)


def require(path: Path, producer: str) -> Path:
    if not path.is_file():
        where = path.parent if path.parent.is_dir() else f"{path.parent} (which does not exist)"
        raise InputError(f"{where} has no {path.name}; it is written by {producer}")
    return path


def load_npz(path: Path, keys: Sequence[str], producer: str) -> dict[str, np.ndarray]:
    require(path, producer)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in keys if k not in z.files]
            if missing:
                raise InputError(f"{path} lacks {', '.join(missing)}; rewrite it with {producer}")
            return {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, OSError, ValueError) as e:
        raise InputError(f"{path} is not a readable .npz ({e}); rewrite it with {producer}") from e


def load_json(path: Path, producer: str) -> dict:
    require(path, producer)
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise InputError(f"{path} is not valid JSON ({e}); rewrite it with {producer}") from e


def read_csv(path: Path, columns: Sequence[str], producer: str) -> list[dict[str, str]]:
    require(path, producer)
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in columns if c not in (reader.fieldnames or [])]
        if missing:
            raise InputError(f"{path} lacks column(s) {', '.join(missing)}; rewrite it with {producer}")
        rows = list(reader)
    if not rows:
        raise InputError(f"{path} holds no rows; it is written by {producer}")
    return rows


def write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[object]]) -> Path:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    atomic_write_text(path, buf.getvalue())
    return path


def announce(paths: Sequence[Path]) -> None:
    """What an analysis command wrote, one line per file."""
    for path in paths:
        print(f"wrote {path}")


def out_dir(arg: str | None, first_input: Path) -> Path:
    """--out if given, else <input>/analysis/."""
    out = Path(arg) if arg else first_input / "analysis"
    out.mkdir(parents=True, exist_ok=True)
    return out


# --- evaluation directories ---------------------------------------------------------------------

def eval_dirs(path: Path, label: str | Sequence[str] | None = None, needs: str = "drift.npz") -> list[Path]:
    """An eval dir itself, RUN_DIR/eval/<label>/ for each --label, or every RUN_DIR/eval/*/ holding `needs`."""
    if not path.is_dir():
        raise InputError(f"{path} does not exist; an evaluation directory is written by {evaluate_cmd(path)}")
    labels = [label] if isinstance(label, str) else list(label or [])
    if labels:
        return [_labelled(path, lab, needs) for lab in labels]
    if (path / needs).is_file() or (path / "eval.json").is_file():
        return [path]
    found = sorted(d for d in (path / "eval").glob("*/") if (d / needs).is_file())
    if not found:
        raise InputError(f"{path} has no {needs} (nor eval/*/{needs}); it is written by {evaluate_cmd(path)}")
    return found


def _labelled(path: Path, label: str, needs: str) -> Path:
    d = path / "eval" / label
    if not d.is_dir():
        raise InputError(f"{path} has no eval/{label}/; it is written by {evaluate_cmd(d)}")
    require(d / needs, evaluate_cmd(d))
    return d


def eval_meta(d: Path) -> dict:
    """eval.json when present (for titles), else {}: the figures need only the array files."""
    return load_json(d / "eval.json", evaluate_cmd(d)) if (d / "eval.json").is_file() else {}


def weighs_mls(mls: bool, mls_weight: float) -> bool:
    """Whether a row's MLS departs from the paper's mean over groups (components.mls_weight, neutral at 1)."""
    return bool(mls) and mls_weight != 1.0


def display_name(d: Path, meta: dict) -> str:
    """'UniFS', 'baseline', '+FSA+LVI' ... from eval.json components, else the directory's label."""
    comps = meta.get("components")
    label = meta.get("label") or d.name
    if not isinstance(comps, dict):
        return label
    on = [k.upper() for k in ("fsa", "lvi", "mls") if comps.get(k)]
    row = "UniFS" if len(on) == 3 else ("baseline" if not on else "+" + "+".join(on))
    weight = comps.get("mls_weight", 1.0)
    return f"{row}, MLS weight {weight:g} ({label})" if weighs_mls(comps.get("mls"), weight) else f"{row} ({label})"


def component_count(meta: dict) -> int:
    comps = meta.get("components")
    return sum(bool(comps.get(k)) for k in ("fsa", "lvi", "mls")) if isinstance(comps, dict) else 0


@dataclass
class Drift:
    drift: np.ndarray          # (episodes, transitions, layers) float, NaN-padded
    layers: list[str]          # depth order
    transitions: np.ndarray    # (episodes,) valid lengths
    success: np.ndarray        # (episodes,) bool
    groups_ran: np.ndarray | None = None     # (episodes, steps, K) bool
    refresh_drift: np.ndarray | None = None  # like drift: against the layer's previous refresh, NaN between
    layer_groups: np.ndarray | None = None   # (layers,) the frequency group of each layer


def load_drift(d: Path) -> Drift:
    path = d / "drift.npz"
    producer = evaluate_cmd(d)
    z = load_npz(path, ("drift", "layers", "transitions", "success"), producer)
    drift = np.asarray(z["drift"], dtype=float)
    layers = [str(x) for x in z["layers"]]
    if drift.ndim != 3 or drift.shape[2] != len(layers):
        raise InputError(f"{path}: drift has shape {drift.shape}, expected (episodes, transitions, "
                         f"{len(layers)} layers); rewrite it with {producer}")
    if not layers or not np.isfinite(drift).any():
        raise InputError(f"{path} holds no drift values (no layers or no transitions); "
                         f"evaluate episodes of more than one prediction step with {producer}")
    groups_ran = np.asarray(z["groups_ran"], dtype=bool) if "groups_ran" in z else None
    refresh, layer_groups = None, None
    if "refresh_drift" in z and "layer_groups" in z and len(z["layer_groups"]):  # older files have neither
        refresh = np.asarray(z["refresh_drift"], dtype=float)
        layer_groups = np.asarray(z["layer_groups"], dtype=int)
        if refresh.shape != drift.shape or layer_groups.shape != (len(layers),):
            raise InputError(f"{path}: refresh_drift {refresh.shape} or layer_groups {layer_groups.shape} does not "
                             f"match drift {drift.shape}; rewrite it with {producer}")
        if groups_ran is None or groups_ran.ndim != 3 or layer_groups.max(initial=0) >= groups_ran.shape[2] \
                or groups_ran.shape[1] < drift.shape[1] + 1:
            raise InputError(f"{path}: groups_ran {None if groups_ran is None else groups_ran.shape} does not cover "
                             f"layer_groups and the transitions; rewrite it with {producer}")
    return Drift(drift, layers, np.asarray(z["transitions"]), np.asarray(z["success"], dtype=bool),
                 groups_ran, refresh, layer_groups)


TRACE_KEYS = ("frames", "chunks", "cameras", "ms", "groups_ran", "drift", "layers")


def load_trace(d: Path) -> dict[str, np.ndarray]:
    return load_npz(d / "trace.npz", TRACE_KEYS, evaluate_cmd(d))


@dataclass
class Latency:
    episode: np.ndarray   # (n,) int
    step: np.ndarray      # (n,) int
    ms: np.ndarray        # (n,) float
    pattern: list[str]    # (n,) groups that ran, like "0+1+2"


def load_latency(d: Path) -> Latency:
    path = d / "latency.csv"
    producer = evaluate_cmd(d)
    rows = read_csv(path, ("episode", "step", "ms", "groups_ran"), producer)
    try:
        return Latency(np.array([int(r["episode"]) for r in rows]), np.array([int(r["step"]) for r in rows]),
                       np.array([float(r["ms"]) for r in rows]), [r["groups_ran"] for r in rows])
    except ValueError as e:
        raise InputError(f"{path}: {e}; rewrite it with {producer}") from e


# --- sweep outputs ------------------------------------------------------------------------------

@dataclass
class Result:
    row: str
    task: str
    train_seed: str
    fsa: bool
    lvi: bool
    mls: bool
    schedule: str
    intervals: str
    ratio: int
    episodes: int
    successes: int
    success_rate: float
    latency_mean_ms: float
    theoretical_speedup: float
    eval_dir: str  # where its eval.json is
    label: str     # the sweep row's label (unique in a sweep; `row` repeats across tasks and schedules)
    mean_task_success_rate: float | None = None  # a suite's mean over its tasks (None in older files)
    per_task: dict[str, float] = field(default_factory=dict)  # a suite task -> its success rate; {} for one task
    refresh: str = ""  # fixed | drift | random; "" in files from before eval.refresh
    flops_per_step: float | None = None  # mean FLOPs of the groups that ran (None in older files)
    drift_share: float | None = None  # share of slow-group refreshes that drift triggered
    mls_weight: float = 1.0  # components.mls_weight; 1 (the paper's mean) in files from before the knob
    ffr_phase: str = "zero"  # train.ffr_phase; zero (the paper's block starts) in files from before the knob

    @property
    def task_success(self) -> float:
        """The row's success on its task: a suite's mean over its tasks (the paper's number), else the rate."""
        return self.success_rate if self.mean_task_success_rate is None else self.mean_task_success_rate


def _bool(s: str) -> bool:
    v = s.strip().lower()
    if v not in ("true", "false", "1", "0"):
        raise ValueError(f"not a boolean: {s!r}")
    return v in ("true", "1")


def _float(s: str) -> float:
    return float(s) if s.strip() else float("nan")


def _optional(s: str | None) -> float | None:
    return float(s) if s and s.strip() else None


def located(eval_dir: str, sweep_dir: Path) -> str:
    """A relative eval_dir is relative to where the sweep ran: here, or else the directory holding
    sweeps_out/ (the runner's default --out), so results read from another directory still resolve."""
    path = Path(eval_dir)
    if path.is_absolute() or path.exists():
        return eval_dir
    beside = sweep_dir.resolve().parent.parent / path
    return str(beside) if beside.exists() else eval_dir


def load_results(sweep_dir: Path) -> list[Result]:
    producer = sweep_cmd(sweep_dir)
    if not sweep_dir.is_dir():
        raise InputError(f"{sweep_dir} does not exist; a sweep output directory is written by {producer}")
    path = sweep_dir / "results.csv"
    rows = read_csv(path, REQUIRED_COLUMNS, producer)
    try:
        return [Result(r["row"], r["task"], r["train_seed"], _bool(r["fsa"]), _bool(r["lvi"]), _bool(r["mls"]),
                       r["schedule"], r["intervals"], int(r["ratio"]), int(r["episodes"]), int(r["successes"]),
                       float(r["success_rate"]), _float(r["latency_mean_ms"]), _float(r["theoretical_speedup"]),
                       located(r["eval_dir"], sweep_dir), r["label"], _optional(r.get("mean_task_success_rate")),
                       {k[len(PER_TASK_PREFIX):]: float(v) for k, v in r.items()
                        if k and k.startswith(PER_TASK_PREFIX) and v and v.strip()},
                       (r.get("refresh") or "").strip(), _optional(r.get("flops_per_step")), _optional(r.get("drift_share")),
                       _optional(r.get("mls_weight")) or 1.0,
                       (r.get("ffr_phase") or "").strip() or "zero")
                for r in rows]
    except ValueError as e:
        raise InputError(f"{path}: {e}; rewrite it with {producer}") from e
