"""python -m analysis.depth_contrast RUN_OR_EVAL_DIR [...] [--vs REFERENCE_DIR ...] [--label L] [--vs-label L]
                                     [--shallow LAYER] [--deep LAYER] [--out DIR]

The drift reversal as a statistic (docs/results.md, "The drift reversal"): for each episode of a fresh
evaluation (every group recomputed at every step), the mean over its transitions of each layer's drift
1 - cos(h_t, h_{t+1}), and the depth contrast log(drift of the deep layer / drift of the shallow layer)
(> 0: the deep layer drifts more). Per evaluation: the median over episodes of each layer's mean from
the shallow to the deep layer, the median contrast, the episodes with a contrast > 0 and a two-sided sign
test of their count. Then each evaluation against its reference (--vs: one for all, or one per input, in
order), paired by episode seed: the median difference of the contrasts and the Wilcoxon signed-rank p,
Holm-corrected over the pairs. With two or more inputs and references, also a test whose unit is the
training: the evaluations' median contrasts, inputs against references (exact Mann-Whitney). A cached
evaluation is refused: its per-step drift is zero between a layer's refreshes by construction. Writes
depth_contrast.md, depth_contrast.csv and depth_contrast_paired.csv.
"""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
from scipy import stats

from analysis.cosine_dynamics import FRESH, schedule_of
from analysis.io import LABEL_HELP, OUT_HELP, Drift, InputError, announce, cli, display_name, eval_dirs, \
    evaluate_cmd, load_drift, load_json, out_dir, write_csv
from analysis.paired import holm
from unifs.atomic import atomic_write_text

CSV_FIXED = ["source", "eval_dir", "episodes"]  # then median_<layer> per layer, then CSV_SUMMARY
CSV_SUMMARY = ["contrast_median", "episodes_contrast_above_0", "sign_test_p"]
PAIRED_HEADER = ["source", "reference", "paired_episodes", "median_difference", "wilcoxon_p", "holm_p"]


@dataclass
class Contrast:
    name: str
    path: Path
    layers: list[str]           # shallow .. deep
    means: np.ndarray           # (episodes, layers): each episode's mean drift over its transitions
    seeds: list[int]            # episode seed of each row of `means`

    @property
    def contrast(self) -> np.ndarray:
        """log(deep / shallow) per episode; NaN where either mean is 0 (no change to compare)."""
        deep, shallow = self.means[:, -1], self.means[:, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.log(deep / shallow)
        return np.where(np.isfinite(c), c, np.nan)

    def sign_test(self) -> tuple[int, int, float]:
        """Episodes with contrast > 0, episodes with a finite contrast, two-sided sign-test p."""
        c = self.contrast[np.isfinite(self.contrast)]
        above, n = int((c > 0).sum()), int((c != 0).sum())
        return above, int(c.size), float(stats.binomtest(above, n).pvalue) if n else 1.0

    def summary(self) -> tuple[np.ndarray, float, int, int, float]:
        """Median over episodes of each layer's mean, median contrast, then `sign_test`'s three values."""
        return (np.nanmedian(self.means, axis=0), float(np.nanmedian(self.contrast)), *self.sign_test())


def layer_span(layers: list[str], shallow: str | None, deep: str | None, where: Path) -> list[int]:
    """Depth indices from the shallow to the deep layer; default the first and last llm.<n> layer."""
    llm = [i for i, name in enumerate(layers) if name.startswith("llm.") and name[4:].isdigit()]
    index = {name: i for i, name in enumerate(layers)}
    for option, name in (("--shallow", shallow), ("--deep", deep)):
        if name is not None and name not in index:
            raise InputError(f"{option} {name}: {where}/drift.npz has no such layer; it has {', '.join(layers)}")
    if (shallow is None or deep is None) and not llm:
        raise InputError(f"{where}/drift.npz has no llm.<n> layer; name the layers with --shallow and --deep")
    lo = index[shallow] if shallow is not None else llm[0]
    hi = index[deep] if deep is not None else llm[-1]
    if lo >= hi:
        raise InputError(f"--shallow {layers[lo]} is not shallower than --deep {layers[hi]} in {where}/drift.npz")
    return list(range(lo, hi + 1))


def episode_means(d: Drift, span: list[int]) -> np.ndarray:
    """(episodes, len(span)): each episode's mean drift over its transitions (NaN for an episode without one)."""
    out = np.full((d.drift.shape[0], len(span)), np.nan)
    for e, n in enumerate(np.asarray(d.transitions, dtype=int)):
        if n > 0:
            out[e] = d.drift[e, :n][:, span].mean(axis=0)
    return out


def episode_seeds(eval_dir: Path, meta: dict, episodes: int) -> list[int]:
    """The episode seeds of drift.npz's rows, from eval.json's per_episode (written in the same order)."""
    path = eval_dir / "eval.json"
    rows = meta.get("per_episode")
    if not isinstance(rows, list) or len(rows) != episodes or not all("seed" in r for r in rows):
        raise InputError(f"{path}: per_episode does not hold the seeds of drift.npz's {episodes} episodes; "
                         f"rewrite both with {evaluate_cmd(eval_dir)}")
    return [int(r["seed"]) for r in rows]


def load_contrast(eval_dir: Path, shallow: str | None, deep: str | None) -> Contrast:
    meta = load_json(eval_dir / "eval.json", evaluate_cmd(eval_dir))
    d = load_drift(eval_dir)
    schedule = schedule_of(meta, d)
    if schedule.measure != FRESH:
        raise InputError(f"{eval_dir} is {schedule.label}: its per-step drift is 0 between a layer's refreshes by "
                         f"construction, so a depth contrast of it builds the reversal in; evaluate the same weights "
                         f"fresh: {evaluate_cmd(eval_dir)} with eval.schedule=ratio_1x and a label of its own")
    span = layer_span(d.layers, shallow, deep, eval_dir)
    run = eval_dir.parent.parent.name if eval_dir.parent.name == "eval" else ""
    name = display_name(eval_dir, meta) + (f", {run}" if run else "")  # a run per training seed: the hash tells them apart
    return Contrast(name, eval_dir, [d.layers[i] for i in span],
                    episode_means(d, span), episode_seeds(eval_dir, meta, d.drift.shape[0]))


def paired(a: Contrast, ref: Contrast) -> tuple[int, float, float]:
    """Episodes of both (by seed) with finite contrasts, the median of a's minus ref's, Wilcoxon p."""
    ca, cr = dict(zip(a.seeds, a.contrast)), dict(zip(ref.seeds, ref.contrast))
    both = [s for s in ca if s in cr and math.isfinite(ca[s]) and math.isfinite(cr[s])]
    if not both:
        raise InputError(f"{a.path} and {ref.path} share no episode seed with a drift to compare; "
                         f"evaluate both with the same eval.seed and eval.episodes")
    diff = np.array([ca[s] - cr[s] for s in both])
    p = float(stats.wilcoxon(diff).pvalue) if np.any(diff != 0) else 1.0
    return len(both), float(np.median(diff)), p


def pairs(inputs: list[Contrast], refs: list[Contrast]) -> list[tuple[Contrast, Contrast]]:
    if len(refs) == 1:
        return [(a, refs[0]) for a in inputs]
    if len(refs) != len(inputs):
        raise InputError(f"{len(inputs)} evaluation(s) against {len(refs)} --vs evaluation(s): give one --vs for "
                         f"all, or one per evaluation, in order")
    return list(zip(inputs, refs))


@dataclass
class AcrossTrainings:
    """The inputs' median contrasts against the references', one value per evaluation (training): the test
    whose unit is the training, not the episode (episodes of one training are not independent trainings)."""
    inputs: list[float]
    references: list[float]
    u: float
    p: float                # exact two-sided Mann-Whitney
    smallest_p: float       # the smallest p these group sizes allow


def across_trainings(inputs: list[Contrast], refs: list[Contrast]) -> AcrossTrainings | None:
    """None unless there are at least two distinct inputs and two distinct references."""
    a = [float(np.nanmedian(c.contrast)) for c in {c.path: c for c in inputs}.values()]
    b = [float(np.nanmedian(c.contrast)) for c in {c.path: c for c in refs}.values()]
    if len(a) < 2 or len(b) < 2:
        return None
    test = stats.mannwhitneyu(a, b, alternative="two-sided", method="exact")
    return AcrossTrainings(a, b, float(test.statistic), float(test.pvalue), min(1.0, 2 / math.comb(len(a) + len(b), len(a))))


def summary_row(c: Contrast) -> list[object]:
    medians, contrast, above, n, p = c.summary()
    return [c.name, str(c.path), n, *(f"{m:.6g}" for m in medians), f"{contrast:.6g}", above, f"{p:.6g}"]


def markdown(contrasts: list[Contrast], comparisons: list[tuple[Contrast, Contrast, tuple[int, float, float], float]],
             trainings: AcrossTrainings | None) -> str:
    layers = contrasts[0].layers
    lines = ["| evaluation | episodes | " + " | ".join(layers) + " | depth contrast, median | episodes with "
             "contrast > 0 | sign test p |", "|---" * (len(layers) + 5) + "|"]
    for c in contrasts:
        medians, contrast, above, n, p = c.summary()
        lines.append(f"| {c.name} | {n} | " + " | ".join(f"{m:.3g}" for m in medians)
                     + f" | {contrast:+.2f} | {above} / {n} | {p:.2g} |")
    if comparisons:
        lines += ["", "| evaluation | against | paired episodes | median difference of contrasts | Wilcoxon p | Holm p |",
                  "|---|---|---|---|---|---|"]
        lines += [f"| {a.name} | {r.name} | {n} | {m:+.2f} | {p:.2g} | {h:.2g} |"
                  for a, r, (n, m, p), h in comparisons]
    if trainings is not None:
        t = trainings
        lines += ["", f"Across trainings (each evaluation's median contrast; the {len(t.inputs)} inputs against the "
                  f"{len(t.references)} references, exact two-sided Mann-Whitney): "
                  f"{', '.join(f'{v:+.2f}' for v in t.inputs)} against {', '.join(f'{v:+.2f}' for v in t.references)}, "
                  f"U = {t.u:g}, p = {t.p:.2g} (the smallest p these numbers of trainings allow: {t.smallest_p:.2g})."]
    return "\n".join(lines) + "\n"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m analysis.depth_contrast", description=__doc__.split("\n\n")[1])
    p.add_argument("inputs", nargs="+", metavar="RUN_OR_EVAL_DIR", help="fresh evaluations (eval dirs, or run dirs with --label)")
    p.add_argument("--vs", action="append", default=[], metavar="REFERENCE_DIR",
                   help="the reference: one for every input, or one per input in order; repeat for several")
    p.add_argument("--label", metavar="LABEL", help=LABEL_HELP + " within each input run dir")
    p.add_argument("--vs-label", metavar="LABEL", help="--label within each --vs dir (default: --label)")
    p.add_argument("--shallow", metavar="LAYER", help="the shallow layer (default: the first llm.<n>)")
    p.add_argument("--deep", metavar="LAYER", help="the deep layer (default: the last llm.<n>)")
    p.add_argument("--out", metavar="DIR", help=OUT_HELP.format("the first RUN_OR_EVAL_DIR"))
    return p


def one_eval_dir(path: str, label: str | None) -> Path:
    """An eval dir as given, or RUN_DIR/eval/<label>/, or a run dir's only evaluation."""
    if (Path(path) / "drift.npz").is_file():
        return Path(path)
    dirs = eval_dirs(Path(path), label)
    if len(dirs) != 1:
        raise InputError(f"{path} holds {len(dirs)} evaluations ({', '.join(d.name for d in dirs)}); choose one with --label")
    return dirs[0]


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    inputs = [load_contrast(one_eval_dir(p, args.label), args.shallow, args.deep) for p in args.inputs]
    refs = [load_contrast(one_eval_dir(p, args.vs_label or args.label), args.shallow, args.deep) for p in args.vs]
    if any(c.layers != inputs[0].layers for c in inputs + refs):
        raise InputError("the evaluations span different layers from --shallow to --deep; compare models of one layout")
    matched = pairs(inputs, refs) if refs else []
    tests = [paired(a, r) for a, r in matched]
    adjusted = holm([p for _, _, p in tests])
    comparisons = [(a, r, t, h) for (a, r), t, h in zip(matched, tests, adjusted)]
    unique = list({c.path: c for c in refs + inputs}.values())
    out = out_dir(args.out, Path(args.inputs[0]))
    header = CSV_FIXED + [f"median_{layer}" for layer in inputs[0].layers] + CSV_SUMMARY
    written = [write_csv(out / "depth_contrast.csv", header, [summary_row(c) for c in unique]),
               write_csv(out / "depth_contrast_paired.csv", PAIRED_HEADER,
                         [[a.name, r.name, n, f"{m:.6g}", f"{p:.6g}", f"{h:.6g}"] for a, r, (n, m, p), h in comparisons])]
    md = out / "depth_contrast.md"
    atomic_write_text(md, markdown(unique, comparisons, across_trainings(inputs, refs)))
    print(md.read_text(), end="")
    announce(written + [md])
    return 0


if __name__ == "__main__":
    cli(main)
