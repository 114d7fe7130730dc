"""analysis.depth_contrast on synthetic evaluation directories with known answers."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from analysis import depth_contrast
from analysis.io import InputError
from proc_helpers import PYTHON, run

LAYERS = ["vision.0", "llm.0", "llm.1", "llm.2", "expert.0"]
NAN = np.nan


def make_eval(run: Path, label: str, means: list[tuple[float, float, float]], seeds: list[int],
              intervals: list[int] = (1, 1, 1), components=(False, False, False)) -> Path:
    """An evaluation whose episode e has two transitions, with llm.0 .. llm.2 drifting `means[e]` on average
    (the two transitions at 0.5x and 1.5x the mean); vision.0 and expert.0 drift 9 (never read). The last
    episode has one transition more, padded in every other."""
    d = run / "eval" / label
    d.mkdir(parents=True)
    n = len(means)
    drift = np.full((n, 3, len(LAYERS)), NAN)
    for e, m in enumerate(means):
        steps = 3 if e == n - 1 else 2
        drift[e, :steps] = 9.0
        factors = [1.0, 1.0, 1.0] if steps == 3 else [0.5, 1.5]
        for t, f in enumerate(factors):
            drift[e, t, 1:4] = [f * x for x in m]
    transitions = np.array([3 if e == n - 1 else 2 for e in range(n)])
    np.savez_compressed(d / "drift.npz", drift=drift, layers=np.array(LAYERS), transitions=transitions,
                        groups_ran=np.ones((n, 4, 3), bool), success=np.ones(n, bool))
    fsa, lvi, mls = components
    (d / "eval.json").write_text(json.dumps({
        "label": label, "schedule": {"name": "x", "intervals": list(intervals)},
        "components": {"fsa": fsa, "lvi": lvi, "mls": mls},
        "per_episode": [{"episode": e, "seed": s, "success": True} for e, s in enumerate(seeds)]}))
    return d


BASE = [(0.2, 0.1, 0.1), (0.4, 0.3, 0.2), (0.1, 0.1, 0.05), (0.3, 0.3, 0.3)]
UNIFS = [(0.2, 0.1, 0.05), (0.4, 0.2, 0.1), (0.1, 0.05, 0.01), (0.3, 0.2, 0.1)]


def test_episode_means_contrast_and_sign_test_are_the_known_values(tmp_path: Path) -> None:
    c = depth_contrast.load_contrast(make_eval(tmp_path / "base", "fresh", BASE, [10, 11, 12, 13]), None, None)
    assert c.layers == ["llm.0", "llm.1", "llm.2"]
    assert c.means == pytest.approx(np.array(BASE))
    expected = [math.log(b[2] / b[0]) for b in BASE]  # log(0.5), log(0.5), log(0.5), 0
    assert c.contrast == pytest.approx(expected)
    above, n, p = c.sign_test()
    assert (above, n) == (0, 4)
    assert p == pytest.approx(stats.binomtest(0, 3).pvalue)  # the tie (contrast 0) is left out: 0 of 3


def test_pairs_are_matched_by_episode_seed_not_by_position(tmp_path: Path) -> None:
    base = make_eval(tmp_path / "base", "fresh", BASE, [10, 11, 12, 13])
    # the same episodes in another order: 12, 10, 13, 11
    unifs = make_eval(tmp_path / "unifs", "fresh1x", [UNIFS[2], UNIFS[0], UNIFS[3], UNIFS[1]], [12, 10, 13, 11],
                      components=(True, True, True))
    a = depth_contrast.load_contrast(unifs, None, None)
    r = depth_contrast.load_contrast(base, None, None)
    n, median, p = depth_contrast.paired(a, r)
    diff = [math.log(u[2] / u[0]) - math.log(b[2] / b[0]) for u, b in zip(UNIFS, BASE)]
    assert n == 4
    assert median == pytest.approx(float(np.median(diff)))
    assert p == pytest.approx(stats.wilcoxon(diff).pvalue)


def test_main_writes_tables_with_holm_over_the_pairs(tmp_path: Path) -> None:
    seeds = [10, 11, 12, 13]
    base = make_eval(tmp_path / "base", "fresh", BASE, seeds)
    u1 = make_eval(tmp_path / "u1", "fresh1x", UNIFS, seeds, components=(True, True, True))
    u2 = make_eval(tmp_path / "u2", "fresh1x", BASE, seeds, components=(True, True, True))  # no difference
    out = tmp_path / "out"
    assert depth_contrast.main([str(tmp_path / "u1"), str(tmp_path / "u2"), "--label", "fresh1x",
                                "--vs", str(base), "--out", str(out)]) == 0
    with open(out / "depth_contrast_paired.csv", newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == depth_contrast.PAIRED_HEADER
        first, second = reader
    p1 = stats.wilcoxon([math.log(u[2] / u[0]) - math.log(b[2] / b[0]) for u, b in zip(UNIFS, BASE)]).pvalue
    assert float(first["wilcoxon_p"]) == pytest.approx(p1, rel=1e-5)
    assert float(first["holm_p"]) == pytest.approx(min(1.0, 2 * p1), rel=1e-5)
    assert (float(second["wilcoxon_p"]), float(second["holm_p"])) == (1.0, 1.0)
    assert first["source"].endswith(", u1") and first["reference"].endswith(", base")
    with open(out / "depth_contrast.csv", newline="") as f:
        head, *summary = csv.reader(f)
    assert len(summary) == 3  # base, u1, u2: the reference once
    assert head[3:6] == ["median_llm.0", "median_llm.1", "median_llm.2"]
    assert "| 0 / 4 |" in (out / "depth_contrast.md").read_text()
    assert u2.is_dir()


def test_a_cached_evaluation_is_refused_with_the_command_that_makes_a_fresh_one(tmp_path: Path) -> None:
    cached = make_eval(tmp_path / "unifs", "train-h4", UNIFS, [10, 11, 12, 13], intervals=[1, 2, 4])
    with pytest.raises(InputError, match=r"cached \(x\[1-2-4\]\).*eval.schedule=ratio_1x"):
        depth_contrast.load_contrast(cached, None, None)


def test_layers_and_pairings_that_cannot_be_compared_are_named(tmp_path: Path) -> None:
    seeds = [10, 11, 12, 13]
    d = make_eval(tmp_path / "base", "fresh", BASE, seeds)
    with pytest.raises(InputError, match="--deep llm.9: .* has no such layer; it has vision.0, llm.0"):
        depth_contrast.load_contrast(d, None, "llm.9")
    with pytest.raises(InputError, match="--shallow llm.2 is not shallower than --deep llm.0"):
        depth_contrast.load_contrast(d, "llm.2", "llm.0")
    c = depth_contrast.load_contrast(d, "vision.0", "llm.1")
    assert c.layers == ["vision.0", "llm.0", "llm.1"]
    other = depth_contrast.load_contrast(make_eval(tmp_path / "other", "fresh", BASE, [20, 21, 22, 23]), None, None)
    with pytest.raises(InputError, match="share no episode seed"):
        depth_contrast.paired(other, depth_contrast.load_contrast(d, None, None))
    with pytest.raises(InputError, match="2 evaluation\\(s\\) against 3 --vs"):
        depth_contrast.pairs([other, other], [other, other, other])


def test_the_command_exits_2_with_one_line_and_writes_nothing_for_a_cached_evaluation(tmp_path: Path) -> None:
    make_eval(tmp_path / "unifs", "train-h4", UNIFS, [10, 11, 12, 13], intervals=[1, 2, 4])
    base = make_eval(tmp_path / "base", "fresh", BASE, [10, 11, 12, 13])
    p = run([PYTHON, "-m", "analysis.depth_contrast", str(tmp_path / "unifs"), "--vs", str(base),
             "--out", str(tmp_path / "o")], timeout=120)
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert p.stderr.startswith("error: ") and "eval.schedule=ratio_1x" in p.stderr
    assert not (tmp_path / "o").exists()


def test_across_trainings_tests_the_evaluations_medians_and_says_the_smallest_p(tmp_path: Path) -> None:
    seeds = [10, 11, 12, 13]
    load = lambda name, means: depth_contrast.load_contrast(make_eval(tmp_path / name, "f", means, seeds), None, None)
    lower = [load(f"u{i}", [(m[0], m[1], m[2] * f) for m in UNIFS]) for i, f in enumerate((0.5, 0.6, 0.7))]
    higher = [load(f"b{i}", [(m[0], m[1], m[2] * f) for m in BASE]) for i, f in enumerate((1.0, 1.1, 1.2))]
    t = depth_contrast.across_trainings(lower, higher)
    assert t.u == 0 and t.p == pytest.approx(0.1) and t.smallest_p == pytest.approx(0.1)  # 2 / C(6, 3)
    assert t.inputs == pytest.approx([float(np.median(c.contrast)) for c in lower])
    assert depth_contrast.across_trainings(lower, higher[:1]) is None
    assert depth_contrast.across_trainings(lower, [higher[0], higher[0]]) is None  # one training given twice
