"""The Slurm launcher without a cluster: sbatch scripts from the sweep file's settings (a stand-in
sbatch captures them), jobs run through submitit's LocalExecutor, failures reported like the local
launcher's; and the torchrun command of a multi-GPU training."""
from __future__ import annotations

import csv
import os
import signal
import sys
import time
from pathlib import Path

import pytest

from model_helpers import sigint_delivered  # noqa: F401  (fixture)
from proc_helpers import run
import yaml
from test_sweep_run import MICRO, demos, sweep_cmd  # noqa: F401  (demos: the micro demo file fixture)

from unifs.errors import SpecError
from unifs.sweep.expand import load_sweep
from unifs.sweep.launch import SlurmLauncher, launcher_of, torchrun
from unifs.sweep.plan import Job, jobs_of, plan_rows
from unifs.sweep.schedule import Schedule

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "experiments" / "unifs.yaml"
SETTINGS = {"partition": "gpu", "time_min": 240, "gpus_per_node": 1, "cpus_per_task": 8, "mem_gb": 32,
            "account": "lab"}


def job(tmp_path: Path, name: str, command: list[str], kind: str = "eval", processes: int = 1, needs: str = "") -> Job:
    """A job of its own run directory, or, given `needs`, an evaluation of that training's run directory."""
    run_dir = tmp_path / "runs" / (needs or name)
    log = run_dir / (f"{name}.out" if needs else f"{kind}.out")
    return Job(kind=kind, name=name, command=command, run_dir=run_dir, log=log, done=False, processes=processes,
               needs=needs)


def sweep_of_three(tmp_path: Path) -> tuple[list[Job], list[Job]]:
    """Trainings a, b (fails, after 3 s) and c, an evaluation of each, and one of a training done before:
    each job appends its name to a file when it starts."""
    order = tmp_path / "order"
    log_start = lambda name: f"open({str(order)!r}, 'a').write({name!r} + ' '); "  # noqa: E731
    trains = [job(tmp_path, name, python(log_start(name) + f"import sys, time; time.sleep({s}); sys.exit({rc})"),
                  kind="train") for name, s, rc in (("a", 0.3, 0), ("b", 3, 3), ("c", 0.3, 0))]
    evals = [job(tmp_path, f"eval-{h}", python(log_start(f"eval-{h}")), needs=h) for h in ("a", "b", "c", "old")]
    return trains, evals


def test_an_evaluation_starts_as_soon_as_its_training_is_done_and_never_after_a_failed_one(tmp_path):
    from unifs.sweep.launch import LocalLauncher

    trains, evals = sweep_of_three(tmp_path)
    schedule, reported = Schedule(trains, evals), []
    LocalLauncher(1).run(schedule, lambda j, rc, s: reported.append((j.name, rc)))
    assert reported == [("eval-old", 0), ("a", 0), ("eval-a", 0), ("b", 3), ("c", 0), ("eval-c", 0)]
    assert (tmp_path / "order").read_text().split() == [name for name, _ in reported]
    assert schedule.skipped == [evals[1]] and schedule.idle


def test_two_slots_evaluate_beside_the_training_still_running(tmp_path):
    """With 2 slots, a's evaluation runs while b trains (b takes 3 s), ahead of c, which waits."""
    from unifs.sweep.launch import LocalLauncher

    trains, evals = sweep_of_three(tmp_path)
    schedule, reported = Schedule(trains, evals), []
    LocalLauncher(2).run(schedule, lambda j, rc, s: reported.append(j.name))
    started = (tmp_path / "order").read_text().split()
    assert sorted(started) == sorted(reported) == ["a", "b", "c", "eval-a", "eval-c", "eval-old"]
    assert started.index("eval-a") < started.index("c") and reported.index("eval-a") < reported.index("b")
    assert schedule.skipped == [evals[1]]


def test_slurm_submits_an_evaluation_when_its_training_is_done_and_never_after_a_failed_one(tmp_path):
    trains, evals = sweep_of_three(tmp_path)
    schedule, reported = Schedule(trains, evals), []
    SlurmLauncher({"cluster": "local", "time_min": 2}, tmp_path / "slurm").run(
        schedule, lambda j, rc, s: reported.append((j.name, rc)))
    assert sorted(reported) == [("a", 0), ("b", 3), ("c", 0), ("eval-a", 0), ("eval-c", 0), ("eval-old", 0)]
    assert reported.index(("eval-a", 0)) > reported.index(("a", 0))
    assert reported.index(("eval-c", 0)) > reported.index(("c", 0))
    assert schedule.skipped == [evals[1]] and not evals[1].log.exists()


def python(code: str) -> list[str]:
    return [sys.executable, "-c", code]


@pytest.fixture
def fake_slurm(tmp_path, monkeypatch) -> Path:
    """srun and sbatch stand-ins on PATH: sbatch keeps each script it is given and answers with a job id.
    SBATCH_FAIL set makes it refuse, as sbatch does a bad partition."""
    bin_dir, scripts = tmp_path / "bin", tmp_path / "sbatch_scripts"
    bin_dir.mkdir()
    scripts.mkdir()
    (bin_dir / "srun").write_text("#!/bin/sh\nexit 0\n")
    (bin_dir / "sbatch").write_text(
        "#!/bin/sh\n"
        'if [ -n "$SBATCH_FAIL" ]; then echo "$SBATCH_FAIL" >&2; exit 1; fi\n'
        f'n=$(ls {scripts} | wc -l); cp "$1" {scripts}/$n.sh; echo "Submitted batch job $((4200 + n))"\n')
    for tool in ("srun", "sbatch"):
        (bin_dir / tool).chmod(0o755)
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    return scripts


def sbatch_flags(script: Path) -> dict[str, str]:
    lines = [ln[len("#SBATCH --"):] for ln in script.read_text().splitlines() if ln.startswith("#SBATCH --")]
    return dict(ln.split("=", 1) if "=" in ln else (ln, "") for ln in lines)


def test_multi_gpu_training_starts_under_torchrun(tmp_path):
    from torch.distributed.run import get_args_parser

    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"base": str(BASE), "overrides": ["train.processes=2"]}))
    sweep = load_sweep(path)
    trains, evals = jobs_of(sweep, plan_rows(sweep, tmp_path / "runs"))
    command = torchrun(trains[0])
    assert command[:3] == [sys.executable, "-m", "torch.distributed.run"]
    args = get_args_parser().parse_args(command[3:])  # what torchrun itself makes of the command line
    assert (args.nproc_per_node, args.standalone, args.module) == ("2", True, True)
    assert args.training_script == "unifs.train"
    assert args.training_script_args == trains[0].command[3:]
    assert torchrun(evals[0]) == evals[0].command  # evaluation: one process
    single = job(tmp_path, "one", [sys.executable, "-m", "unifs.train", str(BASE)], kind="train", processes=1)
    assert torchrun(single) == single.command


def test_sweep_file_settings_reach_the_sbatch_script(tmp_path, fake_slurm):
    launcher = SlurmLauncher(SETTINGS, tmp_path / "slurm")
    train = job(tmp_path, "abc123", [sys.executable, "-m", "unifs.train", str(BASE)], kind="train", processes=2)
    handles = [launcher.submit(train), launcher.submit(job(tmp_path, "abc123", python("pass")))]
    assert [h.job_id for h in handles] == ["4200", "4201"]
    train_flags, eval_flags = (sbatch_flags(fake_slurm / f"{n}.sh") for n in (0, 1))
    expected = {"partition": "gpu", "time": "240", "cpus-per-task": "8", "mem": "32GB", "account": "lab"}
    assert expected.items() <= train_flags.items() and expected.items() <= eval_flags.items()
    assert train_flags["job-name"] == "unifs-train-abc123" and eval_flags["job-name"] == "unifs-eval-abc123"
    assert train_flags["gpus-per-node"] == "2"  # one GPU per torchrun process
    assert eval_flags["gpus-per-node"] == "1"  # the sweep file's: the training's GPUs do not stick
    command, log, cwd = handles[0].submission().args
    assert command == torchrun(train) and log == str(train.log.resolve()) and cwd == str(Path.cwd())


def test_no_gpus_asked_when_the_sweep_file_names_none(tmp_path, fake_slurm):
    SlurmLauncher({"partition": "cpu"}, tmp_path / "slurm").submit(job(tmp_path, "e", python("pass")))
    assert "gpus-per-node" not in sbatch_flags(fake_slurm / "0.sh")


def test_a_refused_submission_is_reported_and_the_others_still_go(tmp_path, fake_slurm, monkeypatch, capsys):
    monkeypatch.setenv("SBATCH_FAIL", "sbatch: error: invalid partition specified: nope")
    jobs = [job(tmp_path, name, python("pass")) for name in ("a", "b")]
    reported = []
    SlurmLauncher({"partition": "nope"}, tmp_path / "slurm").run(Schedule([], jobs), lambda j, rc, s: reported.append((j.name, rc)))
    assert reported == [("a", 1), ("b", 1)]
    assert "invalid partition specified: nope" in jobs[0].log.read_text()
    assert "submission failed" in capsys.readouterr().err


def test_local_cluster_runs_the_jobs_and_reports_each_failure(tmp_path):
    jobs = [job(tmp_path, "ok", python("print('hello from a job')")),
            job(tmp_path, "exit3", python("import sys; sys.exit(3)")),
            job(tmp_path, "lost", ["/nonexistent/python", "-c", "pass"])]  # the submitit job itself raises
    reported = {}
    SlurmLauncher({"cluster": "local", "time_min": 2}, tmp_path / "slurm").run(
        Schedule([], jobs), lambda j, rc, s: reported.update({j.name: rc}))
    assert reported == {"ok": 0, "exit3": 3, "lost": 1}
    assert "hello from a job" in jobs[0].log.read_text()
    lost = jobs[2].log.read_text()
    assert "did not finish" in lost and "submitit logs:" in lost and "_log.err" in lost


@pytest.mark.usefixtures("sigint_delivered")
def test_ctrl_c_cancels_the_jobs_still_running(tmp_path):
    """The sleeper would outlive the test by far (and submitit's own time limit, 10 min): only the
    cancel ends it within the 60 s it is given."""
    pid_file = tmp_path / "sleeper.pid"
    sleeper = job(tmp_path, "sleeper", python(f"import os, time; open({str(pid_file)!r}, 'w').write(str(os.getpid())); "
                                              "time.sleep(3600)"))
    quick = job(tmp_path, "quick", python(f"import os, time\nwhile not os.path.exists({str(pid_file)!r}): time.sleep(0.1)"))

    def interrupt(j: Job, rc: int, seconds: float) -> None:
        raise KeyboardInterrupt  # as Ctrl-C in the runner while it waits

    with pytest.raises(KeyboardInterrupt):
        SlurmLauncher({"cluster": "local", "time_min": 10}, tmp_path / "slurm").run(Schedule([], [sleeper, quick]), interrupt)
    pid = int(pid_file.read_text())
    try:
        deadline = time.monotonic() + 60
        while alive(pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not alive(pid), "the running job was left running"
    finally:
        if alive(pid):
            os.kill(pid, signal.SIGKILL)


def alive(pid: int) -> bool:
    """Running, and not a zombie (a killed process whose parent is gone waits for PID 1 to reap it)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_bad_launcher_settings_name_the_key_and_value(tmp_path, fake_slurm, monkeypatch):
    cases = [({"kind": "slrum"}, r"launcher.kind: 'slrum'"),
             ({"kind": "slurm", "slurm": {"partiton": "gpu"}}, r"unknown key\(s\) \['partiton'\]"),
             ({"kind": "slurm", "slurm": {"time_min": "4h"}}, r"launcher.slurm.time_min: expected minutes.*'4h'"),
             ({"kind": "slurm", "slurm": {"cluster": "debug"}}, r"launcher.slurm.cluster: 'debug'"),
             ({"jobs": 0}, r"launcher.jobs: expected a positive integer, got 0"),
             ({"job": 2}, r"launcher: unknown key\(s\) \['job'\]")]
    for settings, message in cases:
        with pytest.raises(SpecError, match=message):
            launcher_of(settings, None, None, tmp_path)
    monkeypatch.setenv("PATH", "/usr/bin:/bin")  # no srun: not a Slurm machine
    with pytest.raises(SpecError, match="no srun on PATH"):
        launcher_of({}, "slurm", None, tmp_path)


def test_sweep_through_submitit_trains_evaluates_and_reports_a_failed_row(demos, tmp_path):  # noqa: F811
    path = tmp_path / "mini.yaml"
    path.write_text(yaml.safe_dump({
        "name": "mini", "base": str(BASE), "overrides": MICRO + [f"data.path={demos}"],
        "grid": {"row": {"broken": ["data.num_demos=99"], "fine": []}},  # the file has 2 demos
        "launcher": {"slurm": {"cluster": "local", "time_min": 10}}}, sort_keys=False))
    proc = run(sweep_cmd(path, tmp_path) + ["--launcher", "slurm"], timeout=600)
    assert proc.returncode == 1, proc.stdout[-2000:] + proc.stderr[-2000:]
    assert "FAILED" in proc.stdout and "train.out" in proc.stderr
    with open(tmp_path / "out" / "mini" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["row"], r["episodes"]) for r in rows] == [("fine", "1")]
    assert list((tmp_path / "out" / "mini" / "slurm").glob("*_result.pkl"))  # it did go through submitit


def test_a_stopped_local_sweep_stops_its_jobs_and_starts_no_other(tmp_path):
    """SIGTERM to the sweep (a batch job's kill, a time limit) reaches the running job, which can save
    a checkpoint; the job not yet started never starts."""
    import threading

    from unifs.sweep.launch import LocalLauncher

    started, stopped = tmp_path / "started", tmp_path / "stopped"
    worker = python("import pathlib, signal, sys, time\n"
                    f"signal.signal(signal.SIGTERM, lambda *a: (pathlib.Path({str(stopped)!r}).touch(), sys.exit(3)))\n"
                    f"pathlib.Path({str(started)!r}).touch()\n"
                    "time.sleep(60)\n")
    jobs = [job(tmp_path, "long", worker), job(tmp_path, "next", python("pass"))]

    def stop_when_started():
        for _ in range(300):
            if started.exists():
                break
            time.sleep(0.05)
        os.kill(os.getpid(), signal.SIGTERM)

    reported, before = [], signal.getsignal(signal.SIGTERM)
    threading.Thread(target=stop_when_started, daemon=True).start()
    with pytest.raises(KeyboardInterrupt):  # a job that missed the SIGTERM would sleep on and exit 0
        LocalLauncher(1).run(Schedule([], jobs), lambda j, rc, s: reported.append((j.name, rc)))
    assert stopped.exists() and reported == [("long", 3)]
    assert not jobs[1].log.exists()
    assert signal.getsignal(signal.SIGTERM) is before  # the handler is only the sweep's while it runs
