"""`python -m unifs.collect`: real (short) collections, resume, workers, the CLI's errors."""
from __future__ import annotations

import json
import signal
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from test_data import write_libero
from unifs.cli import run_main
from unifs.collect import check_dataset, collector, ensure_dataset, fingerprint
from unifs.collect.__main__ import main as collect_main
from unifs.collect.partial import Partial
from unifs.config import load_spec
from unifs.data import build_loader, load_normalizer
from unifs.envs import make_env
from unifs.errors import SpecError

FAST = ["task=lift", "task.camera_size=24", "task.horizon=120", "collect.episodes=2", "data.num_demos=0"]


def spec_for(out, *extra):
    return load_spec("unifs", [*FAST, f"collect.out={out}", *extra])


def test_collect_writes_layout_and_loads(tmp_path, capsys):
    out = tmp_path / "lift.hdf5"
    assert collect_main([*FAST, f"collect.out={out}"]) == 0
    assert out.is_file() and not (tmp_path / "lift.hdf5.partial").exists()
    with h5py.File(out) as f:
        data = f["data"]
        assert json.loads(data.attrs["problem_info"])["language_instruction"] == "lift the red cube"
        assert data.attrs["env_name"] == "Lift" and json.loads(data.attrs["env_args"])["env_name"] == "Lift"
        assert list(data.keys()) == ["demo_0", "demo_1"]
        demo = data["demo_0"]
        T = demo.attrs["num_samples"]
        assert demo["actions"].shape == (T, 7)
        for key, shape in {"agentview_rgb": (24, 24, 3), "eye_in_hand_rgb": (24, 24, 3), "ee_pos": (3,),
                           "ee_ori": (3,), "gripper_states": (2,), "joint_states": (7,)}.items():
            assert demo["obs"][key].shape == (T, *shape), key
        assert demo["obs/agentview_rgb"].dtype == np.uint8
        assert data.attrs["total"] == sum(data[d].attrs["num_samples"] for d in data)
    spec = spec_for(out, "data.samples_per_traj=4", "train.trajectories_per_batch=2")
    check_dataset(out, spec)
    batch = build_loader(spec, out).next_batch()
    assert batch["images"].shape == (2, 4, 2, 24, 24, 3) and batch["actions"].shape == (2, 4, 8, 7)
    assert np.abs(batch["actions"]).max() <= 1
    assert load_normalizer(out).mask.tolist() == [True] * 6 + [False]
    collect_main([*FAST, f"collect.out={out}"])  # same settings: nothing to do
    assert "up to date" in capsys.readouterr().out
    for check in (collector.collect, lambda spec: check_dataset(out, spec)):  # one check of the settings
        with pytest.raises(SpecError, match="collected with other settings \\(noise: file 0.05, spec 0.1\\)"):
            check(spec_for(out, "collect.noise=0.1"))
    with pytest.raises(SpecError, match="images are 24x24 but task.camera_size=64"):
        check_dataset(out, load_spec("unifs", ["task=lift", "data.num_demos=0", f"data.path={out}"]))



def test_only_a_file_unifs_collected_counts_as_collected(tmp_path):
    out = tmp_path / "libero.hdf5"
    write_libero(out, [5, 6], size=24)
    spec = spec_for(out)
    check_dataset(out, spec)  # a LIBERO file trains as it is: no collect settings to compare
    with pytest.raises(SpecError, match="exists but is not a unifs demo file"):
        collector.collect(spec)  # but collection never takes it for its own

def test_resume_and_workers_give_the_same_demos(tmp_path, monkeypatch):
    spec = spec_for(tmp_path / "a.hdf5")
    ran: list[int] = []
    real = collector.run_attempt

    def counting(env, spec, partial, i):
        ran.append(i)
        return real(env, spec, partial, i)

    # an interrupted run: attempt 0 finished, then the process died
    partial = Partial(tmp_path / "a.hdf5", fingerprint(spec))
    env = make_env(spec.task)
    assert real(env, spec, partial, 0)
    env.close()
    monkeypatch.setattr(collector, "run_attempt", counting)
    ensure_dataset(spec)  # data.path empty: collect.out is the dataset
    assert ran == [1], "the finished attempt is reused, not rerun"
    Partial(tmp_path / "b.hdf5", fingerprint(spec))
    with pytest.raises(SpecError, match="unfinished collection with other settings \\(seed\\)"):
        Partial(tmp_path / "b.hdf5", {**fingerprint(spec), "seed": 3})
    monkeypatch.setattr(collector, "run_attempt", real)
    two = spec_for(tmp_path / "w2.hdf5", "collect.workers=2")
    collector.collect(two)
    with h5py.File(tmp_path / "a.hdf5") as a, h5py.File(tmp_path / "w2.hdf5") as b:
        for d in ("demo_0", "demo_1"):
            np.testing.assert_array_equal(a[f"data/{d}/actions"][()], b[f"data/{d}/actions"][()])
            np.testing.assert_array_equal(a[f"data/{d}/obs/agentview_rgb"][()], b[f"data/{d}/obs/agentview_rgb"][()])


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process table from /proc")
def test_sigterm_to_a_collection_stops_its_workers_and_keeps_the_finished_attempts(tmp_path):
    """`kill` of a 2-worker collection: exit 130 with the resume hint, no worker left waiting on, orphaned
    (10-step attempts: each fails quickly, and a failed attempt is kept as well)."""
    from proc_helpers import running, spawned_workers, start, stop_all, wait_for

    out = tmp_path / "lift.hdf5"
    kept = lambda: list(Path(f"{out}.partial").glob("attempt_*"))  # noqa: E731  finished attempts
    proc = start([sys.executable, "-m", "unifs.collect", *FAST, "task.horizon=10", "collect.episodes=200",
                  "collect.max_attempts=1000", "collect.workers=2", f"collect.out={out}"])
    try:
        wait_for(lambda: kept() and len(spawned_workers(proc.pid)) == 2,
                 "two workers and a first attempt finished", proc, timeout=180)
        workers = spawned_workers(proc.pid)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=60) == 130, proc.output()
        wait_for(lambda: not any(running(pid) for pid in workers), "the workers' end", timeout=30)
        assert "finished demos are kept in" in proc.output()[1] and kept() and not out.exists()
    finally:
        stop_all(proc)  # its session: orphaned workers too
        proc.wait()


@pytest.mark.parametrize("args,message", [
    (["task=juggle"], "no choice 'juggle' in group 'task'"),
    (["task.name=juggle"], "unknown task"),
    (["task=lift", "task.cameras=[agentview,wristcam]", "collect.episodes=1"], "no camera 'wristcam'"),
    (["task=lift", "collect.episodes=0"], "collect.episodes=0"),
])
def test_cli_bad_input_exits_2(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as exc:
        run_main(collect_main, [*args, f"collect.out={tmp_path / 'x.hdf5'}"])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_failing_expert_stops_with_exit_1(tmp_path, capsys):
    out = tmp_path / "x.hdf5"
    args = ["task=lift", "task.horizon=3", "task.camera_size=16", "collect.episodes=1", "collect.max_attempts=2",
            f"collect.out={out}"]
    with pytest.raises(SystemExit) as exc:
        run_main(collect_main, args)
    assert exc.value.code == 1
    assert "only 0 of 1 episodes succeeded in 2 attempts" in capsys.readouterr().err
    assert not out.exists() and sorted(p.name for p in (tmp_path / "x.hdf5.partial").iterdir()) == [
        "attempt_000000.failed", "attempt_000001.failed", "collect.json"]


def test_help_prints_the_usage_without_importing_the_simulator():
    import subprocess
    import sys

    code = ("import sys; from unifs.collect.__main__ import main\n"
            "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
            "print('robosuite imported' if 'robosuite' in sys.modules else 'no robosuite')")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.stdout.startswith("usage: python -m unifs.collect") and proc.stdout.rstrip().endswith("no robosuite")
    assert "robosuite" not in proc.stderr and "WARNING" not in proc.stderr
