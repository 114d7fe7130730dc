"""analysis.ablation_table and analysis.freq_ratio on synthetic results.csv files with known answers."""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from analysis import ablation_table, freq_ratio, paired
from analysis.io import InputError, load_results
from analysis.seed_stats import Estimate, seed_key
from proc_helpers import PYTHON, run
from unifs.results_schema import REQUIRED_COLUMNS

MARKS = {"baseline": (False, False, False), "+FSA": (True, False, False), "UniFS": (True, True, True)}


def result(row: str, task: str, seed: int, success_rate: float, latency: float, ratio: int = 16,
           episodes: int = 20, schedule: str = "fast_to_slow", intervals: str = "1-2-4-8-16") -> dict:
    fsa, lvi, mls = (str(m).lower() for m in MARKS[row])
    return {"row": row, "label": f"{row}_{task}_{seed}", "task": task, "train_seed": seed, "fsa": fsa, "lvi": lvi,
            "mls": mls, "schedule": schedule, "intervals": intervals, "ratio": ratio, "exec_horizon": 8,
            "episodes": episodes, "successes": round(success_rate * episodes), "success_rate": success_rate,
            "latency_mean_ms": latency, "latency_min_ms": 10, "latency_max_ms": 40, "latency_p50_ms": latency,
            "latency_p95_ms": 39, "theoretical_speedup": 2.5, "training_hash": "abc123",
            "eval_dir": f"runs/{row}/eval/{task}"}


def write_results(d: Path, rows: list[dict]) -> Path:
    """results.csv as the first sweeps wrote it: without the timing columns, which readers do not require."""
    d.mkdir(parents=True, exist_ok=True)
    lines = [",".join(REQUIRED_COLUMNS)] + [",".join(str(r[c]) for c in REQUIRED_COLUMNS) for r in rows]
    (d / "results.csv").write_text("\n".join(lines) + "\n")
    return d


# success rate per seed (0, 1, 2) for Spatial and Long, latency per seed (same for both tasks)
SEEDED = {
    "baseline": ([0.90, 0.95, 1.00], [0.80, 0.80, 0.80], [36.0, 37.0, 38.0]),
    "+FSA": ([0.50, 0.60, 0.70], [0.20, 0.30, 0.40], [22.0, 22.0, 22.0]),
    "UniFS": ([1.00, 0.95, 1.00], [0.90, 0.85, 0.80], [22.0, 22.0, 22.0]),
}

SEEDED_MD = """\
| Row | FSA | LVI | MLS | Spatial | Long | Avg. success (%) | Avg. latency (ms) |
|:--|:-:|:-:|:-:|--:|--:|--:|--:|
| baseline | – | – | – | 95.0 ± 2.9 | 80.0 ± 0.0 | 87.5 ± 1.4 | 37.0 ± 0.6 |
| +FSA | ✓ | – | – | 60.0 ± 5.8 | 30.0 ± 5.8 | 45.0 ± 5.8 | **22.0 ± 0.0** |
| UniFS | ✓ | ✓ | ✓ | **98.3 ± 1.7** | **85.0 ± 2.9** | **91.7 ± 1.7** | **22.0 ± 0.0** |

Table: Ablation of the UniFS components. Success rate (%) per task and averaged over tasks; latency is the mean \
per prediction step (ms), averaged over tasks. Mean ± standard error over 3 training seeds (0, 1, 2) where a cell \
has several; 20 evaluation episodes per seed in each cell. Best per column in bold.
"""

SINGLE_TEX = r"""% needs \usepackage{booktabs,amssymb}
\begin{table}[t]
\centering
\caption{Ablation of the UniFS components. Success rate (\%) per task and averaged over tasks; latency is the mean per prediction step (ms), averaged over tasks. Training seed 0; 10 evaluation episodes per cell. Best per column in bold.}
\label{tab:ablation}
\begin{tabular}{ccc|c|c|c}
\toprule
\multicolumn{3}{c|}{\textbf{Components}} & \multicolumn{2}{c|}{\textbf{Success Rate (\%)}} & \textbf{Latency (ms)} \\
\cmidrule(lr){1-3} \cmidrule(lr){4-5} \cmidrule(lr){6-6}
\textbf{FSA} & \textbf{LVI} & \textbf{MLS} & Spatial & Avg. & Avg. \\
\midrule
$\times$ & $\times$ & $\times$ & 97.0 & 97.0 & 36.5 \\ % baseline
$\checkmark$ & $\checkmark$ & $\checkmark$ & \textbf{99.0} & \textbf{99.0} & \textbf{17.8} \\ % UniFS
\bottomrule
\end{tabular}
\end{table}
"""


def seeded_rows() -> list[dict]:
    rows = []
    for row, (spatial, long, latency) in SEEDED.items():
        for seed in range(3):
            rows.append(result(row, "libero_spatial", seed, spatial[seed], latency[seed]))
            rows.append(result(row, "libero_10", seed, long[seed], latency[seed]))
    return rows


def test_standard_error() -> None:
    e = Estimate((90.0, 95.0, 100.0))
    assert e.mean == 95.0 and e.se == pytest.approx(5 / math.sqrt(3))
    assert Estimate((97.0,)).se is None
    assert sorted(["10", "2", "0", "b", "a"], key=seed_key) == ["0", "2", "10", "a", "b"]


def test_ablation_markdown_exact_with_seeds(tmp_path: Path) -> None:
    sweep = write_results(tmp_path / "ablation", seeded_rows())
    assert ablation_table.main([str(sweep)]) == 0
    assert (sweep / "analysis" / "ablation.md").read_text() == SEEDED_MD
    tex = (sweep / "analysis" / "ablation.tex").read_text()
    assert r"\textbf{98.3 $\pm$ 1.7}" in tex and r"37.0 $\pm$ 0.6 \\ % baseline" in tex
    assert r"$\checkmark$ & $\times$ & $\times$ & 60.0 $\pm$ 5.8" in tex


def test_ablation_single_seed_plain_values(tmp_path: Path) -> None:
    rows = [result("baseline", "libero_spatial", 0, 0.97, 36.5, episodes=10),
            result("UniFS", "libero_spatial", 0, 0.99, 17.8, episodes=10)]
    sweep = write_results(tmp_path / "one", rows)
    out = tmp_path / "tables"
    assert ablation_table.main([str(sweep), "--out", str(out)]) == 0
    assert (out / "ablation.tex").read_text() == SINGLE_TEX
    md = (out / "ablation.md").read_text().splitlines()
    assert md[2] == "| baseline | – | – | – | 97.0 | 97.0 | 36.5 |"
    assert md[3] == "| UniFS | ✓ | ✓ | ✓ | **99.0** | **99.0** | **17.8** |"
    assert "Training seed 0; 10 evaluation episodes per cell." in md[-1]


def test_a_cell_with_fewer_seeds_says_so_and_is_never_the_bold_best(tmp_path: Path) -> None:
    """A sweep run in part: +FSA has seed 0 only, with the column's highest value."""
    rows = [r for r in seeded_rows() if r["task"] == "libero_spatial" and (r["row"] != "+FSA" or r["train_seed"] == 0)]
    rows = [{**r, "success_rate": 1.0, "successes": 20} if r["row"] == "+FSA" else r for r in rows]
    sweep = write_results(tmp_path / "part", rows)
    assert ablation_table.main([str(sweep)]) == 0
    md = (sweep / "analysis" / "ablation.md").read_text().splitlines()
    assert md[3] == "| +FSA | ✓ | – | – | 100.0 (n = 1) | 100.0 (n = 1) | 22.0 (n = 1) |"
    assert md[4] == "| UniFS | ✓ | ✓ | ✓ | **98.3 ± 1.7** | **98.3 ± 1.7** | **22.0 ± 0.0** |"
    assert "gives their number (n); the best per column, in bold, is chosen among the cells with the most seeds" in md[-1]
    tex = (sweep / "analysis" / "ablation.tex").read_text()
    assert r"100.0 (n = 1) & 100.0 (n = 1) & 22.0 (n = 1) \\ % +FSA" in tex


def test_ablation_marks_a_row_that_weights_mls_down(tmp_path: Path) -> None:
    """results.csv with the mls_weight column (written since components.mls_weight): a weighted row's MLS mark
    carries its weight, the paper's mean (1) and a file without the column keep the plain mark."""
    weighted = dict(result("UniFS", "lift", 0, 0.9, 20.0), row="UniFS w0.1", label="w", mls_weight=0.1)
    rows = [dict(result("UniFS", "lift", 0, 0.7, 20.0), mls_weight=1.0), weighted]
    sweep = tmp_path / "weighted"
    sweep.mkdir()
    columns = [*REQUIRED_COLUMNS, "mls_weight"]
    (sweep / "results.csv").write_text("\n".join([",".join(columns)] + [",".join(str(r[c]) for c in columns)
                                                                        for r in rows]) + "\n")
    assert [r.mls_weight for r in load_results(sweep)] == [1.0, 0.1]
    assert ablation_table.main([str(sweep)]) == 0
    md = (sweep / "analysis" / "ablation.md").read_text().splitlines()
    assert md[2].startswith("| UniFS | ✓ | ✓ | ✓ | 70.0 |") and md[3].startswith("| UniFS w0.1 | ✓ | ✓ | ✓ (0.1) | **90.0** |")
    assert "weighted by it against the last group's (the paper's mean: 1)" in md[-1]
    assert r"$\checkmark$ (0.1) & \textbf{90.0}" in (sweep / "analysis" / "ablation.tex").read_text()
    plain = write_results(tmp_path / "old", [result("UniFS", "lift", 0, 0.7, 20.0)])
    assert load_results(plain)[0].mls_weight == 1.0


def write_columns(d: Path, rows: list[dict], columns: list[str]) -> Path:
    d.mkdir(parents=True, exist_ok=True)
    (d / "results.csv").write_text("\n".join([",".join(columns)] + [",".join(str(r[c]) for c in columns)
                                                                    for r in rows]) + "\n")
    return d


def test_ablation_marks_a_row_trained_with_sampled_ffr_phases_and_refuses_a_mixed_row(tmp_path: Path) -> None:
    """results.csv's ffr_phase column: a sampled-phase row is marked and the caption says what the mark means;
    a row whose seeds were trained with different phases is an error naming the file and the row."""
    columns = [*REQUIRED_COLUMNS, "mls_weight", "ffr_phase"]
    zero = dict(result("UniFS", "lift", 0, 0.7, 20.0), mls_weight=1.0, ffr_phase="zero")
    phased = dict(zero, row="UniFS phases", label="p", success_rate=0.9, successes=18, ffr_phase="sampled")
    sweep = write_columns(tmp_path / "phases", [zero, phased], columns)
    assert ablation_table.main([str(sweep)]) == 0
    md = (sweep / "analysis" / "ablation.md").read_text().splitlines()
    assert md[2].startswith("| UniFS | ✓ | ✓ | ✓ | 70.0 |") and md[3].startswith("| UniFS phases † | ✓ | ✓ | ✓ | **90.0** |")
    assert "† trained with sampled FFR block phases" in md[-1]
    mixed = write_columns(tmp_path / "mixed", [phased, dict(phased, train_seed=1, label="p1", ffr_phase="zero")],
                          columns)
    with pytest.raises(InputError, match=r"results.csv: row 'UniFS phases' has entries with different .*ffr_phase"):
        ablation_table.build_table(load_results(mixed), mixed / "results.csv")


def test_ablation_gives_a_suite_one_column_per_task_and_its_mean(tmp_path: Path) -> None:
    """Lift (one task) beside lift_colors (a suite, as unifs.sweep.results writes it: its mean and a
    column per task): the suite counts once in the average, by its mean (the paper's Table 1)."""
    from unifs.results_schema import RESULTS_COLUMNS, per_task_column

    colours = {"baseline": (0.50, [0.6, 0.5, 0.4], 9.0), "UniFS": (0.80, [0.9, 0.8, 0.7], 5.0)}
    rows = []
    for row, (mean, per, latency) in colours.items():
        rows.append({**result(row, "lift", 0, 0.70 if row == "baseline" else 0.90, latency, episodes=30),
                     "mean_task_success_rate": 0.70 if row == "baseline" else 0.90})
        suite = result(row, "lift_colors", 0, mean, latency, episodes=30)
        suite["mean_task_success_rate"] = mean
        suite.update({per_task_column(f"lift_{c}"): v for c, v in zip(("red", "green", "blue"), per)})
        rows.append(suite)
    columns = [*RESULTS_COLUMNS, *(per_task_column(f"lift_{c}") for c in ("red", "green", "blue"))]
    d = tmp_path / "colours"
    d.mkdir()
    (d / "results.csv").write_text("\n".join([",".join(columns)] + [",".join(str(r.get(c, "")) for c in columns)
                                                                    for r in rows]) + "\n")
    assert ablation_table.main([str(d)]) == 0
    md = (d / "analysis" / "ablation.md").read_text().splitlines()
    assert md[0] == ("| Row | FSA | LVI | MLS | lift | lift_red | lift_green | lift_blue | lift_colors mean | "
                     "Avg. success (%) | Avg. latency (ms) |")
    assert md[2] == "| baseline | – | – | – | 70.0 | 60.0 | 50.0 | 40.0 | 50.0 | 60.0 | 9.0 |"
    assert md[3] == "| UniFS | ✓ | ✓ | ✓ | **90.0** | **90.0** | **80.0** | **70.0** | **80.0** | **85.0** | **5.0** |"
    assert "a suite's mean is over its tasks" in md[-1]
    tex = (d / "analysis" / "ablation.tex").read_text()
    assert r"\begin{tabular}{ccc|ccccc|c|c}" in tex and r"lift\_colors mean & Avg. & Avg." in tex
    assert ablation_table.main([str(d), "--suite-means", "--out", str(tmp_path / "means")]) == 0
    means = (tmp_path / "means" / "ablation.md").read_text().splitlines()
    assert means[0].startswith("| Row | FSA | LVI | MLS | lift | lift_colors | Avg. success (%) |")
    assert means[3].startswith("| UniFS | ✓ | ✓ | ✓ | **90.0** | **80.0** | **85.0** |")


def test_ablation_rejects_duplicate_cells(tmp_path: Path) -> None:
    rows = [result("UniFS", "libero_spatial", 0, 0.9, 17.0), result("UniFS", "libero_spatial", 0, 0.8, 18.0)]
    with pytest.raises(InputError, match="appears more than once"):
        ablation_table.main([str(write_results(tmp_path / "dup", rows))])


def freq_rows() -> list[dict]:
    spec = {1: ("1-1-1-1-1", [1.0, 0.9], [30.0, 32.0]), 24: ("1-2-6-12-24", [0.95, 0.95], [14.0, 14.0]),
            128: ("1-8-32-64-128", [0.6, 0.7], [12.0, 12.5])}
    return [result("UniFS", task, seed, sr[seed] - 0.1 * (task == "libero_goal"), lat[seed], ratio=ratio,
                   schedule=f"ratio_{ratio}x", intervals=iv)
            for task in ("libero_spatial", "libero_goal") for ratio, (iv, sr, lat) in spec.items()
            for seed in range(2)]


def test_freq_ratio_points_csv_and_figure(tmp_path: Path) -> None:
    sweep = write_results(tmp_path / "freq", freq_rows())
    assert freq_ratio.main([str(sweep)]) == 0
    out = sweep / "analysis"
    for name, header in (("freq_ratio.png", b"\x89PNG\r\n\x1a\n"), ("freq_ratio.pdf", b"%PDF-")):
        data = (out / name).read_bytes()
        assert data.startswith(header) and len(data) > 10 * 1024
    lines = (out / "freq_ratio.csv").read_text().splitlines()
    assert lines[0] == ",".join(freq_ratio.CSV_HEADER)
    assert lines[1] == "libero_spatial,1,2,40,0.95,0.05,31,1,2.5,ratio_1x[1-1-1-1-1]"
    assert lines[3].startswith("libero_spatial,128,2,40,0.65,0.05,12.25,0.25,")
    assert [ln.split(",")[:2] for ln in lines[4:]] == [["libero_goal", "1"], ["libero_goal", "24"],
                                                       ["libero_goal", "128"]]


def test_freq_ratio_refuses_rows_of_different_methods(tmp_path: Path) -> None:
    rows = [result("baseline", "lift", 0, 0.86, 18.4, ratio=1, intervals="1-1-1-1-1"),
            result("+FSA", "lift", 0, 0.28, 10.2), result("UniFS", "lift", 0, 0.76, 8.1)]
    with pytest.raises(InputError, match=r"differ in components: 'baseline' \(fsa=off lvi=off mls=off\), "
                                         r"'\+FSA' \(fsa=on lvi=off mls=off\), 'UniFS'"):
        freq_ratio.main([str(write_results(tmp_path / "ablation", rows))])


def test_freq_ratio_ticks() -> None:
    assert freq_ratio.ticks([1, 128]) == [1, 2, 4, 8, 16, 24, 32, 64, 128]
    assert freq_ratio.ticks([2, 3, 16]) == [2, 3, 4, 8, 16]


def evaluated(tmp_path: Path, row: str, successes: list[bool], seeds: list[int] | None = None,
              schedule: str = "fast_to_slow") -> dict:
    """A results.csv row whose eval_dir holds an eval.json with these per-episode successes."""
    d = tmp_path / "runs" / row / "eval" / f"lift-{schedule}"
    d.mkdir(parents=True)
    seeds = seeds or list(range(100, 100 + len(successes)))
    (d / "eval.json").write_text(json.dumps({"per_episode": [{"episode": i, "seed": s, "success": ok}
                                                             for i, (s, ok) in enumerate(zip(seeds, successes))]}))
    r = result(row, "lift", 0, sum(successes) / len(successes), 10.0, episodes=len(successes), schedule=schedule)
    return {**r, "eval_dir": str(d), "label": f"{row}/{schedule}"}


def test_mcnemar_exact_p_values() -> None:
    assert paired.mcnemar_p(0, 0) == 1.0
    assert paired.mcnemar_p(5, 0) == paired.mcnemar_p(0, 5) == 2 / 2 ** 5   # all 5 discordant one way
    assert paired.mcnemar_p(1, 30) == pytest.approx(2 * 32 / 2 ** 31)
    assert paired.mcnemar_p(3, 3) == 1.0


def test_paired_counts_each_row_against_the_reference(tmp_path: Path) -> None:
    T, F = True, False
    rows = [evaluated(tmp_path, "baseline", [T, T, T, F, T, F]), evaluated(tmp_path, "+FSA", [F, F, T, F, F, F]),
            evaluated(tmp_path, "UniFS", [T, F, T, T, T, F])]
    sweep = write_results(tmp_path / "ablation", rows)
    assert paired.main([str(sweep)]) == 0
    lines = (sweep / "analysis" / "paired.csv").read_text().splitlines()
    assert lines == [",".join(paired.CSV_HEADER),
                     f"lift,0,+FSA,baseline,6,1,4,0,3,{2 / 8:.6g}",
                     "lift,0,UniFS,baseline,6,4,4,1,1,1"]
    md = (sweep / "analysis" / "paired.md").read_text()
    assert "| lift | 0 | +FSA | 1/6 | 4/6 | 0 | 3 | 0.25 |" in md
    assert paired.main([str(sweep), "--reference", "UniFS", "--out", str(tmp_path / "vs_unifs")]) == 0
    assert "lift,0,baseline,UniFS,6,4,4,1,1,1" in (tmp_path / "vs_unifs" / "paired.csv").read_text()


def test_holm_adjusts_step_down_and_keeps_the_input_order() -> None:
    assert paired.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert paired.holm([0.5, 0.9]) == [1.0, 1.0] and paired.holm([]) == []


def test_paired_combines_the_seeds_in_one_exact_stratified_test(tmp_path: Path) -> None:
    T, F = True, False
    outcomes = {  # seed: (baseline, +FSA, UniFS)
        0: ([T, T, T, F], [F, F, T, F], [T, T, T, F]),
        1: ([T, T, F, F], [F, T, F, F], [T, T, T, T]),
    }
    rows = []
    for seed, per_row in outcomes.items():
        for name, successes in zip(("baseline", "+FSA", "UniFS"), per_row):
            rows.append({**evaluated(tmp_path, name, successes, schedule=f"s{seed}"), "train_seed": seed})
    sweep = write_results(tmp_path / "seeds", rows)
    assert paired.main([str(sweep)]) == 0
    lines = (sweep / "analysis" / "paired_combined.csv").read_text().splitlines()
    # +FSA: 2 + 1 episodes only the baseline solved, p = 2 / 2**3; UniFS: 0 and 2 the other way, p = 2 / 2**2
    p_fsa, p_unifs = 2 / 8, 2 / 4
    assert lines == [",".join(paired.COMBINED_HEADER),
                     f"lift,+FSA,baseline,0 1,8,0,3,{p_fsa:.6g},{min(1, 2 * p_fsa):.6g}",
                     f"lift,UniFS,baseline,0 1,8,2,0,{p_unifs:.6g},{max(2 * p_fsa, p_unifs):.6g}"]
    assert "| lift | +FSA | 2 | 8 | 0 | 3 | 0.25 | 0.5 |" in (sweep / "analysis" / "paired.md").read_text()


def test_paired_names_a_row_evaluated_at_several_schedules_by_its_label(tmp_path: Path) -> None:
    rows = [evaluated(tmp_path, "baseline", [True, False]), evaluated(tmp_path, "UniFS", [True, True], schedule="ratio_16x"),
            evaluated(tmp_path, "UniFS", [False, False], schedule="ratio_128x")]
    ps = paired.pairs(load_results(write_results(tmp_path / "smoke", rows)), None)
    assert [(p.row, p.reference, p.only_row, p.only_reference) for p in ps] == [
        ("UniFS/ratio_16x", "baseline", 1, 0), ("UniFS/ratio_128x", "baseline", 0, 1)]


def test_relative_eval_dirs_resolve_beside_sweeps_out(tmp_path: Path) -> None:
    """results.csv names eval dirs relative to where the sweep ran; read from elsewhere they still resolve."""
    project = tmp_path / "project"
    row = evaluated(project, "baseline", [True, False])
    row["eval_dir"] = str(Path(row["eval_dir"]).relative_to(project))
    (found,) = load_results(write_results(project / "sweeps_out" / "ablation", [row]))
    assert Path(found.eval_dir) == (project / row["eval_dir"]).resolve() and Path(found.eval_dir, "eval.json").is_file()


def test_paired_refuses_unpaired_episodes_and_unknown_reference(tmp_path: Path) -> None:
    rows = [evaluated(tmp_path, "baseline", [True, False]), evaluated(tmp_path, "UniFS", [True, True], seeds=[7, 8])]
    sweep = write_results(tmp_path / "ablation", rows)
    with pytest.raises(InputError, match="different episode seeds .* not paired"):
        paired.main([str(sweep)])
    with pytest.raises(InputError, match="--reference 'nope' is not a row of results.csv; rows: baseline, UniFS"):
        paired.main([str(sweep), "--reference", "nope"])


def test_missing_results_exit_2_naming_the_sweep(tmp_path: Path) -> None:
    sweep = tmp_path / "sweeps_out" / "ablation"
    sweep.mkdir(parents=True)
    for module in ("analysis.ablation_table", "analysis.freq_ratio"):
        p = run([PYTHON, "-m", module, str(sweep)], timeout=120)
        assert p.returncode == 2 and "Traceback" not in p.stderr
        assert p.stderr.strip() == (f"error: {sweep} has no results.csv; it is written by `make sweep NAME=ablation` "
                                    "(`python -m unifs.sweep sweeps/ablation.yaml`)")
