"""Training pieces that need no model: learning-rate schedules, the train log on resume, the device,
the machine record."""
from __future__ import annotations

import math

import pytest
import torch

from unifs.config.schema import TrainConfig
from unifs.device import pick_device
from unifs.errors import SpecError
from unifs.machine import cpu_identity, machine
from unifs.train.log import TrainLog
from unifs.train.loop import ffr_phase
from unifs.train.lr import lr_factor


def test_warmup_then_cosine_to_lr_min():
    cfg = TrainConfig(steps=110, warmup_steps=10, lr=1e-3, lr_min=1e-5, lr_schedule="cosine")
    assert lr_factor(0, cfg) == pytest.approx(0.1)
    assert lr_factor(9, cfg) == pytest.approx(1.0)
    assert lr_factor(10, cfg) == pytest.approx(1.0)
    assert lr_factor(60, cfg) == pytest.approx(0.01 + 0.99 * 0.5)
    assert lr_factor(110, cfg) == pytest.approx(0.01)
    assert all(lr_factor(s, cfg) >= lr_factor(s + 1, cfg) for s in range(10, 110))


def test_constant_schedule_without_warmup_is_constant():
    cfg = TrainConfig(steps=50, warmup_steps=0, lr=1e-5, lr_schedule="constant")
    assert {lr_factor(s, cfg) for s in range(50)} == {1.0}


def test_train_log_drops_rows_past_the_resumed_checkpoint(tmp_path):
    path = tmp_path / "train_log.csv"
    log = TrainLog(path, 0)
    for step in range(1, 6):
        log.write({"step": step, "loss": 1.0 / step, "lr": 0.1})
    resumed = TrainLog(path, 3)
    resumed.write({"step": 4, "loss": 9.0, "lr": 0.1})
    lines = path.read_text().splitlines()
    assert lines[0] == "step,loss,lr"
    assert [line.split(",")[0] for line in lines[1:]] == ["1", "2", "3", "4"]
    assert math.isclose(float(lines[-1].split(",")[1]), 9.0)


def test_one_device_choice_for_every_command():
    assert pick_device("cpu") == torch.device("cpu")
    assert pick_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(SpecError, match="train.device=cuda but no CUDA device is available") as err:
            pick_device("cuda")
        assert err.value.key == "train.device"


def test_ffr_phase_is_zero_by_default_and_a_function_of_seed_and_step():
    class Spec:  # only the two fields ffr_phase reads
        def __init__(self, mode: str, seed: int = 0):
            self.train = TrainConfig(ffr_phase=mode, seed=seed)

    intervals = [1, 2, 4, 8, 16]
    assert {ffr_phase(Spec("zero"), s, intervals) for s in range(200)} == {0}
    phases = [ffr_phase(Spec("sampled"), s, intervals) for s in range(400)]
    assert set(phases) == set(range(16))  # every phase of the slowest block
    assert phases == [ffr_phase(Spec("sampled"), s, intervals) for s in range(400)]  # a resumed run draws the same
    assert phases != [ffr_phase(Spec("sampled", seed=1), s, intervals) for s in range(400)]
    assert ffr_phase(Spec("sampled"), 7, [1] * 5) == 0  # nothing is cached: no blocks to shift


CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 26
model\t\t: 2
model name\t: AMD EPYC
stepping\t: 1
flags\t\t: fpu avx512f

processor\t: 1
vendor_id\t: GenuineIntel
model name\t: another block
"""


def test_the_machine_record_names_the_first_cpu_and_what_torch_dispatches_to():
    assert cpu_identity(CPUINFO) == {"vendor": "AuthenticAMD", "family": "26", "model": "2", "name": "AMD EPYC",
                                     "stepping": "1"}
    here = machine()
    assert set(here) == {"cpu", "cpu_capability", "cores", "threads", "gpu"} and here["cpu"]["name"]
    assert here["cpu_capability"] == torch.backends.cpu.get_cpu_capability() and here["threads"] == torch.get_num_threads()
