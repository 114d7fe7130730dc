"""analysis.cosine_dynamics, analysis.drift_rerun, analysis.timing on synthetic evaluation directories."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from analysis import cosine_dynamics, timing
from analysis.io import InputError, load_drift, load_latency
from proc_helpers import PYTHON, ROOT, child_env, run

LAYERS = ["vision.0", "llm.0", "llm.1"]
NAN = np.nan
# 2 episodes, up to 4 transitions, 3 layers; episode 1 has one transition, the rest is padding.
DRIFT = np.array([
    [[1.0, 0.5, 0.0], [2.0, 0.25, NAN], [3.0, 0.75, 0.5], [4.0, 1.0, 1.0]],
    [[5.0, 0.125, 2.0], [NAN, NAN, NAN], [NAN, NAN, NAN], [NAN, NAN, NAN]],
], dtype=np.float32)
# Known answers (linear percentiles of the finite values of each layer):
#   vision.0: 1 2 3 4 5          -> median 3,   q1 2,     q3 4
#   llm.0:    .125 .25 .5 .75 1  -> median .5,  q1 .25,   q3 .75
#   llm.1:    0 .5 1 2           -> median .75, q1 .375,  q3 1.25
MEDIANS, Q1, Q3 = [3.0, 0.5, 0.75], [2.0, 0.25, 0.375], [4.0, 0.75, 1.25]
TRACE_DRIFT = np.vstack([DRIFT[0], [[5.0, 0.125, 2.0]]])  # (steps - 1, layers)
PATTERNS = ["0+1+2", "0", "0+1", "0", "0+1+2", "0"]
MS = [30.0, 10.0, 20.0, 12.0, 32.0, 14.0]


def png_ok(path: Path, min_kb: float = 10) -> None:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > min_kb * 1024, path


def pdf_ok(path: Path) -> None:
    data = path.read_bytes()
    assert data[:5] == b"%PDF-" and len(data) > 2048, path


# a drift refresh (eval.refresh=drift) over the same PATTERNS: thresholds [0, 0.02, 0.1]
WHY = ["every+start+start", "every", "every+drift", "every", "every+drift+max", "every"]
REFRESH_DRIFT = np.full((len(PATTERNS), 3), np.nan, dtype=np.float32)
REFRESH_DRIFT[1:, 1] = [0.01, 0.05, 0.005, 0.04, 0.001]  # group 1 compared after every step's group 0 ...
REFRESH_DRIFT[2, 2] = 0.03  # ... group 2 only where group 1 refreshed by drift (step 4: by its maximum)
THRESHOLDS = [0.0, 0.02, 0.1]


def make_eval(run: Path, label: str = "unifs", components: tuple[bool, bool, bool] = (True, True, True),
              trace: bool = True, refresh: bool = False) -> Path:
    d = run / "eval" / label
    d.mkdir(parents=True)
    steps = len(PATTERNS)
    np.savez_compressed(d / "drift.npz", drift=DRIFT, layers=np.array(LAYERS), transitions=np.array([4, 1]),
                        groups_ran=np.zeros((2, 5, 3), bool), success=np.array([True, False]))
    lines = ["episode,step,ms,groups_ran"] + [f"{e},{i},{MS[i] + e:.4f},{p}" for e in (0, 1)
                                             for i, p in enumerate(PATTERNS)]
    (d / "latency.csv").write_text("\n".join(lines) + "\n")
    fsa, lvi, mls = components
    (d / "eval.json").write_text(json.dumps({"label": label, "task": "libero_spatial",
                                             "components": {"fsa": fsa, "lvi": lvi, "mls": mls}}))
    if trace:
        rng = np.random.default_rng(0)
        np.savez_compressed(
            d / "trace.npz", frames=rng.integers(0, 255, (steps, 2, 8, 12, 3), dtype=np.uint8),
            chunks=rng.random((steps, 4, 7)), cameras=np.array(["agentview", "robot0_eye_in_hand"]),
            ms=np.array(MS), groups_ran=np.array(PATTERNS), drift=TRACE_DRIFT,
            layers=np.array(LAYERS), success=np.array(True), episode=np.array(0),
            **({"why": np.array(WHY), "refresh_drift": REFRESH_DRIFT, "refresh_thresholds": np.array(THRESHOLDS)}
               if refresh else {}))
    return d


def test_layer_stats_known_medians(tmp_path: Path) -> None:
    stats = cosine_dynamics.layer_stats(load_drift(make_eval(tmp_path)))
    assert [s["layer"] for s in stats] == LAYERS
    assert [s["n"] for s in stats] == [5, 5, 4]
    assert [s["median"] for s in stats] == MEDIANS
    assert [s["q1"] for s in stats] == Q1 and [s["q3"] for s in stats] == Q3
    assert [s["iqr"] for s in stats] == [2.0, 0.5, 0.875]
    assert [s["mean"] for s in stats] == pytest.approx([3.0, 0.525, 0.875])


def test_episode_curves_strip_padding(tmp_path: Path) -> None:
    d = load_drift(make_eval(tmp_path))
    assert cosine_dynamics.episode_curves(d, 1).shape == (1, 3)
    with pytest.raises(InputError, match="out of range"):
        cosine_dynamics.episode_curves(d, 2)


def test_compare_writes_figures_and_stats(tmp_path: Path) -> None:
    unifs = make_eval(tmp_path / "run_unifs", "unifs")
    base = make_eval(tmp_path / "run_base", "base", components=(False, False, False))
    out = tmp_path / "out"
    assert cosine_dynamics.main([str(unifs), "--compare", str(tmp_path / "run_base"), "--out", str(out)]) == 0
    png_ok(out / "cosine_dynamics.png")
    pdf_ok(out / "cosine_dynamics.pdf")
    lines = (out / "drift_stats.csv").read_text().splitlines()
    assert lines[0] == ",".join(cosine_dynamics.STATS_HEADER)
    assert len(lines) == 1 + 2 * len(LAYERS)
    first = dict(zip(cosine_dynamics.STATS_HEADER, lines[1].split(",")))  # baseline first, whatever the order
    assert (first["source"], first["eval_dir"], first["layer"]) == ("baseline (base)", str(base), "vision.0")
    assert first["measure"] == "per-step" and first["schedule"] == "" and first["interval"] == ""  # eval.json has none
    assert [float(first[k]) for k in ("median", "q1", "q3")] == [3.0, 2.0, 4.0]
    assert not (tmp_path / "run_unifs" / "analysis").exists()


# A cached evaluation as the cached engine records it: layers of groups 0, 1, 2 at intervals [1, 2, 4];
# episode 0 has 5 steps, episode 1 has 3. A layer's per-step drift is 0 between its refreshes; its drift
# between refreshes is recorded at the transitions into a refresh (steps 2 and 4 for `mid`, 4 for `slow`).
CACHED_LAYERS = ["vision.0", "llm.0", "llm.1"]
RAN = np.zeros((2, 5, 3), bool)
for _e, _pattern in ((0, [[0, 1, 2], [0], [0, 1], [0], [0, 1, 2]]), (1, [[0, 1, 2], [0], [0, 1]])):
    for _t, _groups in enumerate(_pattern):
        RAN[_e, _t, _groups] = True
PER_STEP = np.array([
    [[0.1, 0.0, 0.0], [0.2, 0.5, 0.0], [0.3, 0.0, 0.0], [0.4, 0.25, 2.0]],
    [[0.6, 0.0, 0.0], [0.8, 1.0, 0.0], [NAN, NAN, NAN], [NAN, NAN, NAN]],
])
REFRESH = np.array([
    [[0.1, NAN, NAN], [0.2, 0.5, NAN], [0.3, NAN, NAN], [0.4, 0.25, 2.0]],
    [[0.6, NAN, NAN], [0.8, 1.0, NAN], [NAN, NAN, NAN], [NAN, NAN, NAN]],
])
# Known answers: cached (per step)    vision.0 .1 .2 .3 .4 .6 .8 -> median .35; llm.0 0 0 0 .25 .5 1 -> .125;
#                                      llm.1 0 0 0 0 0 2 -> 0
#                between refreshes     vision.0 the same; llm.0 .25 .5 1 -> .5 (n 3); llm.1 2 (n 1)


def make_cached_eval(run: Path, label: str, schedule: tuple[str, list[int]] | None, refresh: np.ndarray | None = REFRESH,
                     components: tuple[bool, bool, bool] = (True, True, True)) -> Path:
    d = run / "eval" / label
    d.mkdir(parents=True)
    arrays = dict(drift=PER_STEP, layers=np.array(CACHED_LAYERS), transitions=np.array([4, 2]), groups_ran=RAN,
                  success=np.array([True, False]))
    if refresh is not None:
        arrays.update(refresh_drift=refresh, layer_groups=np.array([0, 1, 2]))
    np.savez_compressed(d / "drift.npz", **arrays)
    if schedule is not None:
        fsa, lvi, mls = components
        (d / "eval.json").write_text(json.dumps({
            "label": label, "components": {"fsa": fsa, "lvi": lvi, "mls": mls},
            "schedule": {"name": schedule[0], "intervals": schedule[1]}}))
    return d


def stats_by_measure(path: Path) -> dict[tuple[str, str, str], dict[str, str]]:
    import csv

    with open(path, newline="") as f:
        return {(r["source"], r["measure"], r["layer"]): r for r in csv.DictReader(f)}


def test_between_refreshes_exactly_and_cached_zeros_between_refreshes(tmp_path: Path) -> None:
    d = make_cached_eval(tmp_path / "run", "train-h4", ("ratio_4x", [1, 2, 4]))
    out = tmp_path / "out"
    assert cosine_dynamics.main([str(d), "--out", str(out)]) == 0
    rows = stats_by_measure(out / "drift_stats.csv")
    name = "UniFS (train-h4)"
    assert {m for _, m, _ in rows} == {"cached", "between-refreshes"}
    cached = [rows[(name, "cached", layer)] for layer in CACHED_LAYERS]
    between = [rows[(name, "between-refreshes", layer)] for layer in CACHED_LAYERS]
    assert [float(r["median"]) for r in cached] == pytest.approx([0.35, 0.125, 0.0])
    assert [int(r["n"]) for r in cached] == [6, 6, 6]
    assert [float(r["median"]) for r in between] == pytest.approx([0.35, 0.5, 2.0])
    assert [int(r["n"]) for r in between] == [6, 3, 1]
    assert [float(r["mean"]) for r in between] == pytest.approx([0.4, 1.75 / 3, 2.0])
    assert [(r["group"], r["interval"], r["schedule"]) for r in between] == [
        ("0", "1", "ratio_4x[1-2-4]"), ("1", "2", "ratio_4x[1-2-4]"), ("2", "4", "ratio_4x[1-2-4]")]
    # the slow layer: zero at every per-step transition but its refresh, never zero from refresh to refresh
    drift = load_drift(d)
    slow = cosine_dynamics.between_refresh_values(drift)[2]
    mask = cosine_dynamics.refresh_mask(drift)[:, :, 2]
    assert (drift.drift[:, :, 2][~mask & np.isfinite(drift.drift[:, :, 2])] == 0).all() and (slow > 0).all()
    png_ok(out / "cosine_dynamics.png")


def test_fresh_and_cached_are_told_apart_from_eval_json(tmp_path: Path) -> None:
    """Baseline and UniFS at 1x and UniFS cached: three columns, fresh before cached, and only the cached
    one has a between-refreshes row; the titles say which measure each panel is."""
    unifs = tmp_path / "unifs"
    make_cached_eval(unifs, "ratio_1x-h4", ("ratio_1x", [1, 1, 1]))
    make_cached_eval(unifs, "train-h4", ("ratio_4x", [1, 2, 4]))
    make_cached_eval(tmp_path / "base", "ratio_1x-h4", ("none (FSA off)", [1, 1, 1]), components=(False, False, False))
    out = tmp_path / "out"
    assert cosine_dynamics.main([str(unifs), "--compare", str(tmp_path / "base"), "--out", str(out)]) == 0
    rows = stats_by_measure(out / "drift_stats.csv")
    assert sorted({(source, m) for source, m, _ in rows}) == [
        ("UniFS (ratio_1x-h4)", "fresh"), ("UniFS (train-h4)", "between-refreshes"), ("UniFS (train-h4)", "cached"),
        ("baseline (ratio_1x-h4)", "fresh")]
    sources = cosine_dynamics.load_sources(cosine_dynamics.parser().parse_args(
        [str(unifs), "--compare", str(tmp_path / "base")]))
    assert [(s.name, s.schedule.label) for s in sources] == [
        ("baseline (ratio_1x-h4)", "fresh (1x)"), ("UniFS (ratio_1x-h4)", "fresh (1x)"),
        ("UniFS (train-h4)", "cached (ratio_4x[1-2-4])")]
    fig = cosine_dynamics.figure(sources, [0])
    titles = [ax.get_title() for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert titles[0].splitlines()[:2] == ["baseline (ratio_1x-h4)", "fresh (1x)"]
    assert titles[2].splitlines()[:2] == ["UniFS (train-h4)", "cached (ratio_4x[1-2-4])"]
    assert "fresh (1x): every step, 2 episode(s)" in titles
    assert "between refreshes: each layer from refresh to refresh, 2 episode(s)" in titles
    assert "cached: every step (0 between a layer's refreshes), 2 episode(s)" in titles
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert sum(t.startswith("fresh: every layer refreshes every step") for t in texts) == 2


def test_schedule_from_groups_ran_without_eval_json_and_bad_refresh_drift(tmp_path: Path) -> None:
    d = make_cached_eval(tmp_path / "run", "a", None)
    (source,) = cosine_dynamics.load_sources(cosine_dynamics.parser().parse_args([str(d)]))
    assert source.schedule.measure == "cached" and source.schedule.label == "cached (groups_ran)"
    assert [m for m, _ in source.measures()] == ["cached", "between-refreshes"]
    old = make_cached_eval(tmp_path / "run", "old", ("ratio_4x", [1, 2, 4]), refresh=None)  # before refresh_drift
    (source,) = cosine_dynamics.load_sources(cosine_dynamics.parser().parse_args([str(old)]))
    assert [m for m, _ in source.measures()] == ["cached"]
    bad = REFRESH.copy()
    bad[0, 0, 2] = 0.0  # a value where the slow group did not run
    d = make_cached_eval(tmp_path / "run", "bad", ("ratio_4x", [1, 2, 4]), refresh=bad)
    with pytest.raises(InputError, match=r"bad/drift\.npz: refresh_drift of llm\.1 at episode 0, transition 0 "
                                         r"has a value where groups_ran says its group did not run"):
        cosine_dynamics.main([str(d), "--out", str(tmp_path / "o")])
    assert not (tmp_path / "o").exists()


def read_recording(path: Path) -> tuple[list[str], dict[str, list[tuple[int, float]]], int]:
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    entities = reader.store().schema().entity_paths()
    series: dict[str, list[tuple[int, float]]] = {}
    for chunk in reader.stream():
        batch = chunk.to_record_batch()
        names = batch.schema.names
        if chunk.is_static or "Scalars:scalars" not in names or "step" not in names:
            continue
        steps = batch.column(names.index("step")).to_pylist()
        values = [v[0] for v in batch.column(names.index("Scalars:scalars")).to_pylist()]
        series.setdefault(chunk.entity_path, []).extend(zip(steps, values))
    return entities, series, len(reader.blueprints())


def test_rerun_recording_loads_back(tmp_path: Path) -> None:
    run = tmp_path / "run"
    make_eval(run)
    out = tmp_path / "out"
    assert cosine_dynamics.main([str(run), "--out", str(out), "--rerun"]) == 0
    entities, series, blueprints = read_recording(out / "drift.rrd")
    expected = {f"/drift/{layer}" for layer in LAYERS} | {
        "/camera/agentview", "/camera/robot0_eye_in_hand", "/action/chunk", "/latency/ms", "/log/groups_ran",
        "/groups/0", "/groups/1", "/groups/2"} | {f"/action/dim_{k}" for k in range(7)}
    assert expected <= set(entities)
    assert blueprints == 1
    # drift of transition t (between steps t and t+1) is logged at step t+1
    assert sorted(series["/drift/vision.0"]) == [(1, 1.0), (2, 2.0), (3, 3.0), (4, 4.0), (5, 5.0)]
    assert sorted(series["/groups/1"]) == [(i, float("1" in p)) for i, p in enumerate(PATTERNS)]
    assert not list(out.glob(".*tmp*"))
    assert not any(e.startswith("/refresh") for e in entities)  # a fixed schedule compares no drift


def test_rerun_recording_shows_when_drift_refreshed_each_group(tmp_path: Path) -> None:
    run = tmp_path / "run"
    make_eval(run, refresh=True)
    out = tmp_path / "out"
    assert cosine_dynamics.main([str(run), "--out", str(out), "--rerun"]) == 0
    entities, series, _ = read_recording(out / "drift.rrd")
    assert {"/refresh/drift/1", "/refresh/drift/2", "/refresh/threshold/1", "/refresh/by_drift/1"} <= set(entities)
    close = lambda pairs: [(t, pytest.approx(v)) for t, v in sorted(pairs)]  # noqa: E731  (float32 drift)
    assert sorted(series["/refresh/drift/1"]) == close([(1, 0.01), (2, 0.05), (3, 0.005), (4, 0.04), (5, 0.001)])
    assert sorted(series["/refresh/drift/2"]) == close([(2, 0.03)])  # compared once, below its threshold
    assert sorted(series["/refresh/by_drift/1"]) == [(0, 0.0), (1, 0.0), (2, 1.0), (3, 0.0), (4, 1.0), (5, 0.0)]
    assert sorted(series["/refresh/by_drift/2"]) == [(i, 0.0) for i in range(6)]
    assert len(series["/refresh/threshold/1"]) == 6 and all(v == pytest.approx(0.02) for _, v in series["/refresh/threshold/1"])


def test_rerun_step_lines_say_why_and_what_drift_was_compared() -> None:
    from analysis.drift_rerun import step_text

    trace = {"groups_ran": np.array(PATTERNS), "ms": np.array(MS), "why": np.array(WHY), "refresh_drift": REFRESH_DRIFT}
    assert step_text(trace, 2) == ("step 2: groups 0+1 ran (every+drift), drift compared: group 1 0.05, group 2 0.03, "
                                   "20.00 ms")
    assert step_text({"groups_ran": np.array(PATTERNS), "ms": np.array(MS)}, 0) == "step 0: groups 0+1+2 ran, 30.00 ms"


def test_recording_names() -> None:
    from analysis.drift_rerun import recording_names

    assert recording_names([Path("r/eval/a")]) == ["drift.rrd"]
    assert recording_names([Path("r1/eval/a"), Path("r2/eval/b")]) == ["drift_a.rrd", "drift_b.rrd"]
    assert recording_names([Path("r1/eval/a"), Path("r2/eval/a")]) == ["drift_r1_a.rrd", "drift_r2_a.rrd"]


def test_label_and_episode_mean_the_same_in_every_command_and_repeat(tmp_path: Path) -> None:
    run = tmp_path / "run"
    make_eval(run, "a")
    make_eval(run, "b", components=(False, False, False))
    make_eval(run, "c")
    out = tmp_path / "out"
    # two of the three evaluations, two episodes each: rows (a) for episodes 0 and 1, then (b)
    assert cosine_dynamics.main([str(run), "--label", "a", "--label", "b", "--episode", "0", "--episode", "1",
                                 "--out", str(out)]) == 0
    png_ok(out / "cosine_dynamics.png")
    sources = {line.split(",")[1] for line in (out / "drift_stats.csv").read_text().splitlines()[1:]}
    assert sources == {str(run / "eval" / "a"), str(run / "eval" / "b")}
    fig = cosine_dynamics.figure(cosine_dynamics.load_sources(cosine_dynamics.parser().parse_args(
        [str(run), "--label", "a", "--episode", "1", "--episode", "0"])), [1, 0])
    panels = [ax.get_title().splitlines()[-1] for ax in fig.axes if ax.get_label() != "<colorbar>"]
    assert panels == ["episode 1 (failure), every step", "episode 0 (success), every step",
                      "every step (schedule unknown), 2 episode(s)"]
    assert timing.main([str(run), "--label", "a", "--episode", "1", "--out", str(tmp_path / "t")]) == 0
    with pytest.raises(InputError, match="timing draws one evaluation; give one --label"):
        timing.main([str(run), "--label", "a", "--label", "b"])


def test_timing_marks_and_figure(tmp_path: Path) -> None:
    d = make_eval(tmp_path / "run")
    lat = load_latency(d)
    chosen = timing.select(lat, None, None)
    assert list(chosen) == [0]
    ms = lat.ms[chosen[0]]
    stats = timing.pattern_stats(ms, [lat.pattern[i] for i in chosen[0]])
    assert list(stats) == ["0", "0+1", "0+1+2"]
    assert stats["0"] == {"count": 3, "mean": 12.0, "min": 10.0, "max": 14.0}
    assert [round(v, 6) for _, v, _ in timing.marks(stats, ms)] == [12.0, round(118 / 6, 6), 31.0]
    out = tmp_path / "out"
    assert timing.main([str(d), "--episode", "0", "--episode", "1", "--out", str(out)]) == 0
    png_ok(out / "timing.png")
    pdf_ok(out / "timing.pdf")
    rows = (out / "timing.csv").read_text().splitlines()
    assert rows[0] == "pattern,groups,count,mean_ms,min_ms,max_ms"
    assert rows[1] == "0,1,6,12.5000,10.0000,15.0000" and rows[-1].startswith("all,,12,")
    with pytest.raises(InputError, match="no episode 5"):
        timing.select(lat, [5], None)


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return run([PYTHON, "-m", *args], env=child_env(RERUN_TELEMETRY="0"), timeout=120)


def test_missing_files_exit_2_naming_the_producer(tmp_path: Path) -> None:
    make_eval(tmp_path / "run", trace=False)
    p = run_cli("analysis.cosine_dynamics", str(tmp_path / "run"), "--rerun", "--out", str(tmp_path / "o"))
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "trace.npz" in p.stderr and f"python -m unifs.evaluate {tmp_path / 'run'} eval.label=unifs" in p.stderr
    assert not (tmp_path / "o").exists()  # nothing written before the check
    empty = tmp_path / "empty"
    empty.mkdir()
    p = run_cli("analysis.timing", str(empty))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert "latency.csv" in p.stderr and "python -m unifs.evaluate" in p.stderr


def test_missing_drift_in_process(tmp_path: Path) -> None:
    d = make_eval(tmp_path / "run")
    (d / "drift.npz").unlink()
    with pytest.raises(InputError, match=r"has no drift\.npz.*python -m unifs\.evaluate"):
        cosine_dynamics.main([str(d)])
    (d / "drift.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="not a readable .npz"):
        cosine_dynamics.main([str(d)])


def test_open_viewer_messages(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from analysis import drift_rerun

    path = tmp_path / "drift.rrd"
    monkeypatch.setattr(drift_rerun, "viewer_executable", lambda: None)
    assert "not installed" in drift_rerun.open_viewer(path)
    monkeypatch.setattr(drift_rerun, "viewer_executable", lambda: "/bin/true")
    monkeypatch.setattr(drift_rerun.sys, "platform", "linux")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert drift_rerun.open_viewer(path).startswith("no display")


def read_grpc_stream(port: int, seconds: float) -> bytes:
    """What a viewer receives: the gRPC-web stream of the server's ReadMessages (an empty request), for a while."""
    import http.client

    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=seconds)
    conn.request("POST", "/rerun.sdk_comms.v1alpha1.MessageProxyService/ReadMessages", body=b"\x00\x00\x00\x00\x00",
                 headers={"content-type": "application/grpc-web+proto", "x-grpc-web": "1"})
    response = conn.getresponse()
    assert response.status == 200 and response.getheader("content-type") == "application/grpc-web+proto"
    data = b""
    try:
        while chunk := response.read1(65536):  # the stream stays open: read until the timeout
            data += chunk
    except TimeoutError:
        pass
    conn.close()
    return data


def test_serve_gives_the_web_viewer_and_the_recording_over_http(tmp_path: Path) -> None:
    """--serve as a user runs it: the printed URL's page, the viewer's code, and the recording the viewer
    reads, all fetched over HTTP; SIGTERM stops it cleanly. (A real browser opening the page:
    scripts/check-rerun-viewer.py, docs/analysis.md.)"""
    import re
    import signal
    import time
    import urllib.parse
    import urllib.request

    make_eval(tmp_path / "run", "unifs")
    env = child_env(RERUN_TELEMETRY="0")
    proc = subprocess.Popen([PYTHON, "-m", "analysis.cosine_dynamics", str(tmp_path / "run"), "--serve",
                             "--web-port", "0", "--grpc-port", "0", "--out", str(tmp_path / "o")], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        lines, url = [], None
        deadline = time.time() + 240
        while url is None and time.time() < deadline and (line := proc.stdout.readline()):
            lines.append(line)
            if m := re.search(r"open (http://localhost:(\d+)/\?url=(\S+))", line):
                url, web_port, grpc_url = m.group(1), int(m.group(2)), urllib.parse.unquote(m.group(3))
        assert url, "".join(lines)
        grpc_port = int(re.fullmatch(r"rerun\+http://localhost:(\d+)/proxy", grpc_url).group(1))
        assert (tmp_path / "o" / "drift.rrd").is_file()  # the file is written as with --rerun
        assert f"ssh -N -L {web_port}:localhost:{web_port} -L {grpc_port}:localhost:{grpc_port}" in "".join(lines + [proc.stdout.readline()])
        page = urllib.request.urlopen(url, timeout=30).read().decode()
        assert "re_viewer_bg.wasm" in page and "re_viewer.js" in page
        with urllib.request.urlopen(f"http://localhost:{web_port}/re_viewer_bg.wasm", timeout=30) as wasm:
            assert wasm.status == 200 and wasm.read(4) == b"\x00asm"
        stream = read_grpc_stream(grpc_port, 8.0)
        assert b"unifs_drift/UniFS (unifs)" in stream  # the recording, by its id
        for name in (b"agentview", b"robot0_eye_in_hand", b"groups_ran"):  # camera and text-log entities
            assert name in stream, name
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=60)
        assert proc.returncode == 0 and "stopped serving" in out and "Traceback" not in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_serve_refuses_a_port_in_use(tmp_path: Path) -> None:
    import socket

    from analysis import drift_rerun

    with socket.socket() as taken:
        taken.bind(("0.0.0.0", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(InputError, match=rf"--grpc-port {port}: the port is in use .* or --grpc-port 0 for any free one"):
            drift_rerun.free_port(port, "--grpc-port")
