"""Every command refuses bad input the same way: exit 2, one `error: ...` line, no traceback
(unifs.cli.run_main). Run as the user runs them: child processes, from another working directory."""
from __future__ import annotations

from proc_helpers import PYTHON, ROOT, finish, one_line_error, start

UNIFS = str(ROOT / "experiments" / "unifs.yaml")


def test_bad_input_exits_2_with_one_line_and_no_traceback(tmp_path):
    empty_run = tmp_path / "run"
    empty_run.mkdir()
    commands = {  # command -> what its one line says
        "unifs.run": ([UNIFS, "trainn.steps=5"], "unknown key 'trainn'; did you mean 'train'?"),
        "unifs.train": ([UNIFS, "train.steps=0"], "train.steps=0: must be >= 1"),
        "unifs.sweep": ([str(tmp_path / "nope.yaml")], "nope.yaml: no such spec file"),
        "unifs.evaluate.snapshots": ([str(empty_run)], f"{empty_run}: not a run directory (no config.yaml)"),
    }
    # all four at once: each pays its imports, and the two cores share them
    procs = {module: start([PYTHON, "-m", module, *args], cwd=tmp_path) for module, (args, _) in commands.items()}
    for module, proc in procs.items():
        line = one_line_error(finish(proc, timeout=180))
        assert commands[module][1] in line, f"{module}: {line}"
    assert not (tmp_path / "runs").exists(), "a refused command made a run directory"
