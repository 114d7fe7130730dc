"""A person's check of `python -m analysis.cosine_dynamics ... --serve`, in a real headless browser.

    python scripts/check-rerun-viewer.py [EVAL_DIR] [--screenshot viewer.png] [--chromium /usr/bin/chromium]

It serves a recording as a user would (the command in a subprocess, on free ports), opens the URL
that the command prints in Debian's Chromium driven by Playwright, and passes when the page has
loaded the web viewer and received the recording: the bytes of the viewer's gRPC-web stream hold
the recording's id and every camera's entity. It writes a screenshot of the viewer for a person to
look at. Without EVAL_DIR it makes a small synthetic evaluation (the one the tests use).

Needs: `apt-get install chromium` and `pip install playwright` (its own browser download is not
needed: the system Chromium is started, with the flags this machine's closed network wants).
Exit status 0 when the check passed, 1 when it failed, 2 when a requirement is missing.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# As the machine notes say Chromium must start here: no sandbox as root, no GPU, and none of its
# background connections, which a closed network refuses by the dozen.
CHROMIUM_FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
# Wraps window.fetch before the viewer starts: a copy of the gRPC-web stream (ReadMessages) is read
# here, so the check sees what the page received.
TAP = """
window.__unifs = {bytes: 0, text: "", calls: 0};
const realFetch = window.fetch.bind(window);
window.fetch = async (input, init) => {
  const response = await realFetch(input, init);
  const url = String((input && input.url) || input);
  if (!url.includes("ReadMessages") || !response.body) return response;
  window.__unifs.calls += 1;
  const [mine, theirs] = response.body.tee();
  (async () => {
    const reader = mine.getReader();
    for (;;) {
      const {done, value} = await reader.read();
      if (done) break;
      window.__unifs.bytes += value.length;
      for (let i = 0; i < value.length && window.__unifs.text.length < 8e6; i += 32768) {
        window.__unifs.text += String.fromCharCode.apply(null, value.subarray(i, i + 32768));
      }
    }
  })();
  return new Response(theirs, {status: response.status, statusText: response.statusText, headers: response.headers});
};
"""


def synthetic_eval(root: Path) -> Path:
    sys.path.insert(0, str(ROOT / "tests"))
    from test_analysis_dynamics import make_eval  # the tests' small evaluation directory

    return make_eval(root / "run", "unifs")


def start_serving(eval_dir: Path, out: Path) -> tuple[subprocess.Popen, str]:
    env = {**os.environ, "RERUN_TELEMETRY": "0", "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    proc = subprocess.Popen([sys.executable, "-m", "analysis.cosine_dynamics", str(eval_dir), "--serve", "--web-port", "0",
                             "--grpc-port", "0", "--out", str(out)], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 180
    lines = []
    while time.time() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if m := re.search(r"open (http://\S+)", line):
            return proc, m.group(1)
    proc.kill()
    raise SystemExit("the command printed no URL:\n" + "".join(lines))


def check(url: str, recording: str, cameras: list[str], chromium: str, screenshot: Path, wait_s: float) -> list[str]:
    from playwright.sync_api import sync_playwright

    problems = []
    with sync_playwright() as pw, tempfile.TemporaryDirectory() as profile:
        browser = pw.chromium.launch_persistent_context(profile, executable_path=chromium, headless=True,
                                                        args=CHROMIUM_FLAGS, viewport={"width": 1400, "height": 900})
        page = browser.pages[0] if browser.pages else browser.new_page()
        page.add_init_script(TAP)
        wasm = []
        page.on("response", lambda r: wasm.append(r.status) if r.url.endswith(".wasm") else None)
        page.goto(url, wait_until="load", timeout=120_000)
        deadline = time.time() + wait_s
        got = {}
        while time.time() < deadline:
            got = page.evaluate("window.__unifs")
            if recording in got["text"] and all(c in got["text"] for c in cameras):
                break
            time.sleep(1)
        print(f"page: {got.get('calls', 0)} ReadMessages call(s), {got.get('bytes', 0)} bytes received after "
              f"{wait_s - max(0.0, deadline - time.time()):.0f} s", flush=True)
        time.sleep(3)  # let the viewer draw what it received
        try:
            page.screenshot(path=str(screenshot), timeout=120_000)
            print(f"screenshot: {screenshot}")
        except Exception as err:  # a slow software renderer: the check is the bytes, the picture is for a person
            print(f"no screenshot ({type(err).__name__}: {str(err).splitlines()[0]})")
        browser.close()
    if not wasm or any(s != 200 for s in wasm):
        problems.append(f"the web viewer's wasm did not load (statuses {wasm})")
    if not got.get("calls"):
        problems.append("the page never asked the gRPC server for the recording (no ReadMessages call)")
    elif recording not in got["text"]:
        problems.append(f"the page received {got['bytes']} bytes of the gRPC stream, without the recording id {recording}")
    missing = [c for c in cameras if c not in got.get("text", "")]
    if missing:
        problems.append(f"the stream the page received names no entity of camera(s) {missing}")
    return problems


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("eval_dir", nargs="?", type=Path, help="an evaluation directory with drift.npz and trace.npz "
                        "(default: a small synthetic one)")
    parser.add_argument("--screenshot", type=Path, default=Path("rerun-viewer.png"))
    parser.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    parser.add_argument("--wait", type=float, default=90.0, help="seconds to wait for the recording to arrive")
    args = parser.parse_args()
    try:
        import playwright  # noqa: F401
    except ImportError:
        print("needs playwright: pip install playwright", file=sys.stderr)
        return 2
    if not Path(args.chromium).is_file():
        print(f"needs Chromium at {args.chromium}: apt-get install chromium", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        eval_dir = args.eval_dir or synthetic_eval(Path(tmp))
        import numpy as np

        with np.load(eval_dir / "trace.npz") as z:
            cameras = [str(c) for c in z["cameras"]]
        sys.path.insert(0, str(ROOT))
        from analysis.io import display_name, eval_meta

        recording = f"unifs_drift/{display_name(eval_dir, eval_meta(eval_dir))}"
        proc, url = start_serving(eval_dir, Path(tmp) / "out")
        print(f"serving: {url}")
        try:
            problems = check(url, recording, cameras, args.chromium, args.screenshot.resolve(), args.wait)
        finally:
            proc.terminate()
            proc.wait(30)
    for p in problems:
        print(f"FAILED: {p}", file=sys.stderr)
    if not problems:
        print(f"passed: the browser loaded the viewer and received recording {recording}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
