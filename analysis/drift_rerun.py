"""A Rerun recording of one evaluated episode (trace.npz), to scrub through in the Rerun viewer.

Time line "step" (prediction steps). Entities:
  drift/<layer>        1 - cos(h_{t-1}, h_t) of each hidden state, logged at step t (t >= 1)
  camera/<name>        every camera image at each step (JPEG)
  action/chunk         the predicted (executed) action chunk, a (T, action_dim) tensor
  action/dim_<k>       the chunk's first action, one scalar series per dimension
  groups/<g>           1 when layer group g ran at that step, else 0
  latency/ms           that step's latency
  log/groups_ran       a text line per step: which groups ran, why each did, the drift compared, how long it took
With eval.refresh=drift (trace.npz's refresh_drift; traces from before it lack these):
  refresh/drift/<g>     the drift of group g's input since its last refresh, at each step it was compared
  refresh/threshold/<g> group g's threshold (eval.drift_thresholds), where finite
  refresh/by_drift/<g>  1 at the steps where that drift refreshed group g, else 0

`serve` sends the same recordings to the Rerun web viewer instead of a file: a gRPC server holds them,
rerun-sdk's own web viewer is served over HTTP, and any browser that can reach both ports (through an
SSH port forward from a machine without a display) opens them.
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
from pathlib import Path
from typing import Sequence
from urllib.parse import quote

import numpy as np

from analysis.io import InputError
from analysis.style import depth_colors
from unifs.atomic import atomic_path

os.environ.setdefault("RERUN_TELEMETRY", "0")

import rerun as rr  # noqa: E402
import rerun.blueprint as rrb  # noqa: E402

JPEG_QUALITY = 90


def entity(*parts: str) -> str:
    return "/".join(rr.escape_entity_path_part(str(p)) for p in parts)


def groups_matrix(patterns: Sequence[str]) -> np.ndarray:
    """(steps, K) 0/1 from patterns like '0+1+2' ('none' or '' for no group)."""
    ran = [[int(g) for g in p.split("+")] if p not in ("", "none") else [] for p in patterns]
    k = max((max(r) for r in ran if r), default=-1) + 1
    m = np.zeros((len(ran), k), dtype=float)
    for i, r in enumerate(ran):
        m[i, r] = 1.0
    return m


def blueprint(cameras: Sequence[str], refresh: bool = False) -> rrb.Blueprint:
    cams = [rrb.Spatial2DView(origin=entity("camera", c), name=c) for c in cameras]
    views = [rrb.TimeSeriesView(origin="refresh", name="drift refresh: drift compared, threshold, triggers")] if refresh else []
    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin="drift", name="drift per layer"),
        rrb.TimeSeriesView(origin="groups", name="groups ran"),
        *views,
        rrb.TimeSeriesView(origin="latency", name="latency (ms)"),
        rrb.TimeSeriesView(origin="action", name="first action of the chunk"),
        rrb.TensorView(origin="action/chunk", name="action chunk"),
    )
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(*cams, rrb.TextLogView(origin="log")), plots),
                         collapse_panels=True)


def send_series(rec: rr.RecordingStream, path: str, steps: np.ndarray, values: np.ndarray,
                name: str, color: Sequence[float] | None = None) -> None:
    style = rr.SeriesLines(names=[name], colors=[color] if color is not None else None)
    rec.log(path, style, static=True)
    rec.send_columns(path, indexes=[rr.TimeColumn("step", sequence=steps)],
                     columns=rr.Scalars.columns(scalars=np.asarray(values, dtype=float)))


def log_series(rec: rr.RecordingStream, trace: dict[str, np.ndarray]) -> None:
    drift, layers = np.asarray(trace["drift"], dtype=float), [str(x) for x in trace["layers"]]
    colors = [[int(255 * c) for c in rgba[:3]] for rgba in depth_colors(len(layers))]
    for j, layer in enumerate(layers):
        send_series(rec, entity("drift", layer), np.arange(1, drift.shape[0] + 1), drift[:, j], layer, colors[j])
    steps = np.arange(len(trace["ms"]))
    send_series(rec, "latency/ms", steps, trace["ms"], "ms")
    ran = groups_matrix([str(p) for p in trace["groups_ran"]])
    for g in range(ran.shape[1]):
        send_series(rec, entity("groups", str(g)), steps, ran[:, g], f"group {g}")
    first = np.asarray(trace["chunks"], dtype=float)[:, 0, :]
    for k in range(first.shape[1]):
        send_series(rec, entity("action", f"dim_{k}"), np.arange(first.shape[0]), first[:, k], f"dim {k}")
    if has_refresh(trace):
        log_refresh(rec, trace)


def has_refresh(trace: dict[str, np.ndarray]) -> bool:
    """The trace has the drift compared by a drift refresh (eval.refresh=drift) at some step."""
    return "refresh_drift" in trace and bool(np.isfinite(np.asarray(trace["refresh_drift"], dtype=float)).any())


def log_refresh(rec: rr.RecordingStream, trace: dict[str, np.ndarray]) -> None:
    """refresh/*: per group, the drift compared at each step, its threshold, and the steps drift refreshed it."""
    drift = np.asarray(trace["refresh_drift"], dtype=float)
    why = [str(w).split("+") for w in trace["why"]]
    thresholds = np.asarray(trace.get("refresh_thresholds", []), dtype=float)
    steps = np.arange(drift.shape[0])
    for g in range(1, drift.shape[1]):
        seen = np.isfinite(drift[:, g])
        if not seen.any():
            continue
        send_series(rec, entity("refresh", "drift", str(g)), steps[seen], drift[seen, g], f"group {g} drift")
        if g < len(thresholds) and np.isfinite(thresholds[g]):
            send_series(rec, entity("refresh", "threshold", str(g)), steps, np.full(len(steps), thresholds[g]),
                        f"group {g} threshold")
        by_drift = [float(len(w) > g and w[g] == "drift") for w in why]
        send_series(rec, entity("refresh", "by_drift", str(g)), steps, by_drift, f"group {g} refreshed by drift")


def step_text(trace: dict[str, np.ndarray], i: int) -> str:
    """The log line of step i: groups, why each ran and the drift compared (where the trace has them), ms."""
    reasons = f" ({trace['why'][i]})" if "why" in trace else ""
    drift = np.asarray(trace["refresh_drift"][i], dtype=float) if "refresh_drift" in trace else np.array([])
    compared = ", ".join(f"group {g} {v:.4g}" for g, v in enumerate(drift) if np.isfinite(v))
    return (f"step {i}: groups {trace['groups_ran'][i]} ran{reasons}, "
            + (f"drift compared: {compared}, " if compared else "") + f"{float(trace['ms'][i]):.2f} ms")


def log_steps(rec: rr.RecordingStream, trace: dict[str, np.ndarray]) -> None:
    frames, chunks, cameras = trace["frames"], trace["chunks"], [str(c) for c in trace["cameras"]]
    for i in range(frames.shape[0]):
        rec.set_time("step", sequence=i)
        for c, cam in enumerate(cameras):
            rec.log(entity("camera", cam), rr.Image(frames[i, c]).compress(jpeg_quality=JPEG_QUALITY))
        if i < chunks.shape[0]:
            rec.log("action/chunk", rr.Tensor(np.asarray(chunks[i], dtype=np.float32), dim_names=["t", "dim"]))
        if i < len(trace["ms"]):
            rec.log("log/groups_ran", rr.TextLog(step_text(trace, i)))


def write_recording(trace: dict[str, np.ndarray], path: Path, name: str) -> Path:
    """Write one recording to `path` (atomically) and return it."""
    rec = rr.RecordingStream("unifs_drift", recording_id=f"unifs_drift/{name}")
    with atomic_path(path) as tmp:
        rec.save(tmp, default_blueprint=blueprint([str(c) for c in trace["cameras"]], has_refresh(trace)))
        log_series(rec, trace)
        log_steps(rec, trace)
        rec.disconnect()  # flushes and finalises the file (footer), before the rename
    return path


def slug(text: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in text).strip("_.") or "eval"


def recording_names(dirs: Sequence[Path]) -> list[str]:
    """drift.rrd for one evaluation; drift_<label>.rrd (drift_<run>_<label>.rrd on a clash) for several."""
    if len(dirs) == 1:
        return ["drift.rrd"]
    labels = [slug(d.name) for d in dirs]
    names = [lab if labels.count(lab) == 1 else f"{slug(d.parent.parent.name)}_{lab}" for d, lab in zip(dirs, labels)]
    return [f"drift_{n}.rrd" if names.count(n) == 1 else f"drift_{n}_{i}.rrd" for i, n in enumerate(names)]


def write_all(dirs: Sequence[Path], traces: Sequence[dict[str, np.ndarray]], names: Sequence[str],
              out: Path) -> list[Path]:
    """One recording per evaluation directory (file named as recording_names says), titled by `names`."""
    return [write_recording(t, out / f, n) for t, f, n in zip(traces, recording_names(dirs), names)]


def viewer_executable() -> str | None:
    beside = Path(sys.executable).with_name("rerun")
    return shutil.which("rerun") or (str(beside) if beside.is_file() else None)


def open_viewer(path: Path) -> str:
    """Open `path` in the Rerun viewer when one is installed and a display exists; say what happened."""
    exe = viewer_executable()
    if exe is None:
        return f"the Rerun viewer is not installed (pip install rerun-sdk); open it later with: rerun {path}"
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        return (f"no display to open the Rerun viewer on; serve the recording to a browser instead with --serve "
                f"(works through an SSH port forward), or copy {path} and run: rerun {path.name}")
    subprocess.Popen([exe, str(path)], start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return f"opened {path} in the Rerun viewer ({exe})"


WEB_PORT, GRPC_PORT = 9090, 9876  # rerun's own defaults (`rerun --serve-web`)


def free_port(port: int, option: str) -> int:
    """`port` if nothing listens on it (0: any free port); else an InputError naming the option."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        try:
            sock.bind(("0.0.0.0", port))
        except OSError:
            raise InputError(f"{option} {port}: the port is in use (another viewer being served?); pick another "
                             f"port, or {option} 0 for any free one") from None
        return sock.getsockname()[1]


def viewer_url(web_port: int, grpc_port: int, host: str = "localhost") -> str:
    """The page to open: the web viewer, told where the recordings are."""
    return f"http://{host}:{web_port}/?url={quote(f'rerun+http://{host}:{grpc_port}/proxy', safe='')}"


def serve(traces: Sequence[dict[str, np.ndarray]], names: Sequence[str], web_port: int = WEB_PORT,
          grpc_port: int = GRPC_PORT) -> tuple[tuple[int, int], list[rr.RecordingStream]]:
    """Serve one recording per trace over gRPC on `grpc_port` and the web viewer over HTTP on `web_port`
    (0: any free port). Returns the (web, gRPC) ports and the recording streams: the servers live as long
    as the streams (and the process) do."""
    grpc_port, web_port = free_port(grpc_port, "--grpc-port"), free_port(web_port, "--web-port")
    streams, url = [], ""
    for trace, name in zip(traces, names):
        rec = rr.RecordingStream("unifs_drift", recording_id=f"unifs_drift/{name}")
        layout = blueprint([str(c) for c in trace["cameras"]], has_refresh(trace))
        if not url:  # the first recording starts the server; the others send into it
            url = rec.serve_grpc(grpc_port=grpc_port, default_blueprint=layout)
        else:
            rec.connect_grpc(url, default_blueprint=layout)
        log_series(rec, trace)
        log_steps(rec, trace)
        rec.flush()
        streams.append(rec)
    try:
        import rerun.web

        rerun.web.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=url)
    except RuntimeError as err:
        raise InputError(f"--web-port {web_port}: the web viewer could not start ({err})") from None
    return (web_port, grpc_port), streams


def serve_until_stopped(web_port: int, grpc_port: int, count: int, stop: threading.Event | None = None) -> None:
    """Say where to look, then keep the servers up until Ctrl-C or SIGTERM (or `stop`)."""
    stop = stop or threading.Event()
    print(f"serving {count} recording(s) to the Rerun web viewer; Ctrl-C stops.\n"
          f"  open {viewer_url(web_port, grpc_port)}\n"
          f"  from another machine, forward both ports first: ssh -N -L {web_port}:localhost:{web_port} "
          f"-L {grpc_port}:localhost:{grpc_port} THIS_HOST", flush=True)
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    try:
        while not stop.wait(0.5):
            pass
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
    print("stopped serving", flush=True)
