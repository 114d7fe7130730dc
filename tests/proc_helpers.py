"""The commands under test as child processes: this checkout's code, from its root, within a time bound.

Every child gets a timeout; one that runs past it is killed with everything it started (its own
session) and the test fails with the child's output, instead of blocking CI until its own limit.
Children import this checkout's `unifs` (ROOT first on PYTHONPATH), whatever the working
directory of pytest and however the package is installed.
"""
from __future__ import annotations

import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable, Sequence

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable


def child_env(**extra: str) -> dict[str, str]:
    """os.environ with ROOT first on PYTHONPATH, plus `extra`."""
    env = {**os.environ, **extra}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    return env


def tail(text: str | bytes | None, chars: int = 3000) -> str:
    if isinstance(text, bytes):
        text = text.decode(errors="replace")
    return (text or "")[-chars:]


class Child(subprocess.Popen):
    """A child whose stdout and stderr go to temporary files (a pipe nobody reads while the test
    waits could fill and stall it), read back by `output()`."""

    def output(self) -> tuple[str, str]:
        texts = []
        for f in self.files:
            f.seek(0)
            texts.append(f.read().decode(errors="replace"))
        return texts[0], texts[1]


def start(cmd: Sequence[str], *, cwd: Path | str = ROOT, env: dict | None = None, merge: bool = False) -> Child:
    """Start `cmd` from `cwd` in a session of its own (`stop_all` reaches its children too);
    merge=True sends stderr into stdout."""
    out, err = tempfile.TemporaryFile(), tempfile.TemporaryFile()
    proc = Child(list(cmd), cwd=cwd, env=env or child_env(), start_new_session=True, stdout=out,
                 stderr=out if merge else err)
    proc.files = (out, err)
    return proc


def stop_all(proc: subprocess.Popen, sig: int = signal.SIGKILL) -> None:
    """`sig` to the child's whole session (its own children included), if it is still there."""
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


def finish(proc: Child, timeout: float) -> subprocess.CompletedProcess:
    """Wait for `proc` up to `timeout` s; past that, kill its session and fail with its output."""
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_all(proc)
        proc.wait()
        out, err = proc.output()
        pytest.fail(f"`{shlex.join(proc.args)}` ran past {timeout:.0f} s and was killed; its output:\n"
                    f"{tail(out)}\n{tail(err)}", pytrace=False)
    except BaseException:  # pytest itself interrupted: leave nothing running
        stop_all(proc)
        proc.wait()
        raise
    out, err = proc.output()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def run(cmd: Sequence[str], *, timeout: float, cwd: Path | str = ROOT, env: dict | None = None,
        merge: bool = False) -> subprocess.CompletedProcess:
    """subprocess.run(cmd, capture_output=True, text=True) from ROOT, failing the test past `timeout` s."""
    return finish(start(cmd, cwd=cwd, env=env, merge=merge), timeout)


def wait_for(event: Callable[[], bool], what: str, proc: Child | None = None,
             timeout: float = 600, poll: float = 0.2) -> None:
    """Wait until `event()` holds. Fails with the child's output if `proc` ends first or `timeout` s
    pass (a bound against a hang, not a speed requirement: it is far above the expected time)."""
    deadline = time.monotonic() + timeout
    while not event():
        if proc is not None and proc.poll() is not None:
            out, err = proc.output()
            pytest.fail(f"waiting for {what}: `{shlex.join(proc.args)}` ended first (exit {proc.returncode}); "
                        f"its output:\n{tail(out)}\n{tail(err)}", pytrace=False)
        if time.monotonic() > deadline:
            if proc is not None:
                stop_all(proc)
                proc.wait()
                out, err = proc.output()
                pytest.fail(f"{what} did not happen in {timeout:.0f} s; output of `{shlex.join(proc.args)}`:\n"
                            f"{tail(out)}\n{tail(err)}", pytrace=False)
            pytest.fail(f"{what} did not happen in {timeout:.0f} s", pytrace=False)
        time.sleep(poll)


def one_line_error(proc: subprocess.CompletedProcess) -> str:
    """The one line of a command refused on bad input: exit 2, `error: ...` on stderr, no traceback."""
    output = f"exit {proc.returncode}\nstdout:\n{tail(proc.stdout)}\nstderr:\n{tail(proc.stderr)}"
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2, output
    assert "Traceback" not in proc.stderr, output
    assert len(lines) == 1 and lines[0].startswith("error: "), output
    return lines[0]


def stat_fields(proc_dir: Path) -> list[str] | None:
    """The fields of PROC_DIR/stat after the command name (state, parent pid, ...); None once it is gone."""
    try:
        return (proc_dir / "stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None


def spawned_workers(parent: int) -> list[int]:
    """The multiprocessing workers (spawn_main) whose parent is `parent`, from /proc."""
    pids = []
    for proc_dir in Path("/proc").glob("[0-9]*"):
        fields = stat_fields(proc_dir)
        try:
            cmdline = (proc_dir / "cmdline").read_bytes()
        except OSError:  # gone meanwhile
            continue
        if fields is not None and int(fields[1]) == parent and b"spawn_main" in cmdline:
            pids.append(int(proc_dir.name))
    return pids


def running(pid: int) -> bool:
    fields = stat_fields(Path(f"/proc/{pid}"))
    return fields is not None and fields[0] != "Z"
