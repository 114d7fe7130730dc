"""The spec system: composition rules, overrides, typed validation, error paths, training hash."""
from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
import yaml

from proc_helpers import PYTHON, run
from unifs.config import dump_spec, load_spec, training_diff, training_hash
from unifs.config.fields import field_doc
from unifs.config.load import explain_spec, load_with_provenance
from unifs.config.schema import Spec
from unifs.errors import SpecError

ROOT = Path(__file__).resolve().parents[1]
UNIFS = ROOT / "experiments" / "unifs.yaml"
SHIPPED_HASHES = {"unifs": "184071619c4b", "baseline": "0a1b292098d3",  # experiments/<name>.yaml
                  "unifs_lift_colors": "8d41117fd61c", "baseline_lift_colors": "d518b3cc4f76",
                  "unifs_lift_colors_film": "fb4b778ba279", "unifs_mls_w01": "0e742a530a18",
                  "unifs_mls_w01_phase": "8148479a1848", "unifs_lift_colors_w01_phase": "7efbc405ba59",
                  "baseline_lift_colors_film": "3a72ce3de7a9", "unifs_lift_colors_grasp": "173c32a0e06a",
                  "baseline_lift_colors_grasp": "a36e04c6e87b", "unifs_lift_colors_grasp_w01_phase": "1901e7b8a43f",
                  "unifs_stack_grasp_w01_phase": "7e5fd5cf55f9", "baseline_stack_grasp": "1eb632e0c31b",
                  "unifs_stack_grasp_500": "35c6aa728f47"}


def write(path: Path, data: dict | str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


@pytest.fixture
def exp(tmp_path: Path) -> Path:
    """A small experiments/ tree of its own: two model choices, two train choices."""
    write(tmp_path / "model" / "tiny.yaml", (ROOT / "experiments/model/tiny.yaml").read_text())
    write(tmp_path / "model" / "wide.yaml", {"model": {"llm": {"hidden_size": 256}, "latents": ["llm.0", "llm.3"]}})
    write(tmp_path / "train" / "short.yaml", {"train": {"steps": 10, "lr": 0.1}})
    write(tmp_path / "train" / "long.yaml", {"train": {"steps": 999}})
    return tmp_path


# -- composition ------------------------------------------------------------------------------

def test_defaults_merge_in_order_then_own_keys_on_top(exp):
    write(exp / "train" / "wide_lr.yaml", {"train": {"lr": 0.2}, "model": {"llm": {"hidden_size": 256},
                                                                        "latents": ["llm.0", "llm.3"]}})
    spec_file = write(exp / "e.yaml", {
        "defaults": [{"model": "tiny"}, {"train": "wide_lr"}],
        "train": {"lr": 0.5},
    })
    spec = load_spec(spec_file)
    assert spec.model.llm.hidden_size == 256  # the later entry merged after tiny
    assert spec.model.llm.intermediate_size == 256 and spec.model.llm_image_pool == 2  # deep merge kept tiny's other keys
    assert spec.model.latents == ["llm.0", "llm.3"]  # lists replace
    assert spec.train.lr == 0.5  # own keys on top


def test_a_group_listed_twice_in_defaults_is_refused_naming_it(exp):
    spec_file = write(exp / "e.yaml", {"defaults": [{"model": "tiny"}, {"model": "wide"}]})
    with pytest.raises(SpecError, match=r"e\.yaml: defaults lists group 'model' twice \('tiny' and 'wide'\)"):
        load_spec(spec_file)


def test_group_override_switches_and_adds_entries(exp):
    spec_file = write(exp / "e.yaml", {"defaults": [{"model": "tiny"}, {"train": "short"}]})
    assert load_spec(spec_file, ["train=long"]).train.steps == 999
    assert load_spec(spec_file, ["train=long"]).train.lr == Spec().train.lr  # short no longer merged
    plain = write(exp / "plain.yaml", {"defaults": [{"model": "tiny"}]})
    assert load_spec(plain, ["train=short"]).train.steps == 10


def test_a_group_the_spec_does_not_list_applies_on_top_of_its_keys(exp, tmp_path):
    spec_file = write(exp / "e.yaml", {"defaults": [{"model": "tiny"}], "train": {"steps": 5}})
    assert load_spec(spec_file, ["train=long"]).train.steps == 999  # added: acts like an override
    listed = write(exp / "l.yaml", {"defaults": [{"model": "tiny"}, {"train": "short"}], "train": {"steps": 5}})
    assert load_spec(listed, ["train=long"]).train.steps == 5  # switched in place: the file's keys stay on top
    resolved = write(tmp_path / "run" / "config.yaml", dump_spec(load_spec(UNIFS)))
    assert load_spec(resolved, ["task=stack"]).task.name == "stack"  # a saved run's spec lists no defaults


def test_a_base_composes_first_and_the_spec_switches_its_groups_and_keys(exp):
    write(exp / "root.yaml", {"defaults": [{"model": "tiny"}, {"train": "short"}],
                              "train": {"lr": 0.3, "warmup_steps": 7}, "data": {"window": 32}})
    write(exp / "mid.yaml", {"base": "root.yaml", "train": {"warmup_steps": 3}})
    leaf = write(exp / "leaf.yaml", {"base": "mid.yaml", "defaults": [{"model": "wide"}, {"train": "long"}],
                                     "data": {"window": 48}})
    spec, prov, _ = load_with_provenance(leaf)
    assert spec.model.llm.hidden_size == 256 and spec.model.latents == ["llm.0", "llm.3"]  # switched in place
    assert spec.train.steps == 999  # the leaf's group choice replaced the root's
    assert (spec.train.lr, spec.train.warmup_steps, spec.data.window) == (0.3, 3, 48)  # own keys, the base's first
    assert prov.source_of(("train", "lr")).endswith("root.yaml")
    assert prov.source_of(("train", "warmup_steps")).endswith("mid.yaml")
    assert spec.run.name == "leaf"
    assert training_hash(spec) == training_hash(load_spec(exp / "root.yaml", ["model=wide", "train=long",
                                                                           "train.warmup_steps=3", "data.window=48"]))


@pytest.mark.parametrize("base, message", [
    ("missing.yaml", r"e\.yaml: base 'missing\.yaml' does not exist; experiment files: .*e\.yaml"),
    ("../e.yaml", r"e\.yaml: 'base' must name an experiment file, like 'unifs\.yaml' \(no folder\); got '\.\./e\.yaml'"),
    (["e.yaml"], r"e\.yaml: 'base' must name an experiment file"),
])
def test_a_bad_base_is_refused_naming_the_spec(exp, base, message):
    spec_file = write(exp / "e.yaml", {"base": base})
    with pytest.raises(SpecError, match=message):
        load_spec(spec_file)


def test_bases_in_a_cycle_are_refused_naming_the_cycle(exp):
    write(exp / "a.yaml", {"base": "b.yaml"})
    write(exp / "b.yaml", {"base": "a.yaml"})
    with pytest.raises(SpecError, match=r"a\.yaml: 'base' files form a cycle: .*a\.yaml -> .*b\.yaml -> .*a\.yaml"):
        load_spec(exp / "a.yaml")


def test_a_spec_outside_the_repo_can_build_on_a_shipped_experiment(tmp_path):
    mine = write(tmp_path / "mine.yaml", {"base": "unifs.yaml", "train": {"steps": 123}})
    assert training_hash(load_spec(mine)) == training_hash(load_spec(UNIFS, ["train.steps=123"]))


def test_package_schedules_are_available_everywhere(exp):
    spec_file = write(exp / "e.yaml", {"defaults": [{"model": "tiny"}]})
    assert load_spec(spec_file, ["schedule=ratio_128x"]).schedule.intervals == [1, 8, 32, 64, 128]


def test_named_schedules_are_nested_and_span_1x_to_128x():
    for path in sorted((ROOT / "experiments/schedule").glob("ratio_*.yaml")):
        spec = load_spec(UNIFS, [f"schedule={path.stem}"])
        n = spec.schedule.intervals
        assert f"ratio_{n[-1] // n[0]}x" == path.stem == spec.schedule.name
    assert load_spec(UNIFS).schedule.intervals == [1, 2, 4, 8, 16]
    assert load_spec(UNIFS, ["schedule=ratio_1x"]).schedule.intervals == [1, 1, 1, 1, 1]


# -- overrides --------------------------------------------------------------------------------

def test_key_overrides_are_parsed_as_yaml():
    spec = load_spec(UNIFS, ["train.steps=7", "train.lr=1e-5", "components.mls=false",
                             "model.latents=[llm.0]", "run.dir=/tmp/x y", "task.instruction="])
    assert spec.train.steps == 7 and spec.train.lr == 1e-5 and spec.components.mls is False
    assert spec.model.latents == ["llm.0"] and spec.run.dir == "/tmp/x y" and spec.task.instruction == ""


def test_plus_adds_a_key_the_spec_does_not_set(exp):
    spec_file = write(exp / "e.yaml", {"defaults": [{"model": "tiny"}], "train": {"lr": 0.2}})
    assert load_spec(spec_file, ["+train.steps=3"]).train.steps == 3
    with pytest.raises(SpecError, match=r"already sets 'train.lr'.*write train.lr=0.3"):
        load_spec(spec_file, ["+train.lr=0.3"])


def test_later_override_wins():
    assert load_spec(UNIFS, ["train.steps=1", "train.steps=2"]).train.steps == 2


def test_eval_schedule_name_fills_intervals_and_explicit_intervals_win():
    spec = load_spec(UNIFS, ["eval.schedule=ratio_32x"])
    assert spec.eval.intervals == [1, 4, 8, 16, 32] and spec.inference_intervals() == [1, 4, 8, 16, 32]
    spec = load_spec(UNIFS, ["eval.schedule=ratio_32x", "eval.intervals=[1,1,2,2,4]"])
    assert spec.eval.intervals == [1, 1, 2, 2, 4] and spec.eval.schedule == "custom"
    assert load_spec(UNIFS).inference_intervals() == [1, 2, 4, 8, 16]
    assert load_spec(ROOT / "experiments/baseline.yaml").inference_intervals() == [1] * 5


def test_overriding_schedule_intervals_relabels_it():
    assert load_spec(UNIFS, ["schedule.intervals=[1,2,4,8,32]"]).schedule.name == "custom"


def test_overrides_apply_left_to_right_group_switches_included():
    later_switch = load_spec(UNIFS, ["schedule.intervals=[1,1,1,1,2]", "schedule=ratio_4x"]).schedule
    assert (later_switch.name, later_switch.intervals) == ("ratio_4x", [1, 1, 1, 2, 4])
    later_key = load_spec(UNIFS, ["schedule=ratio_4x", "schedule.intervals=[1,1,1,1,2]"]).schedule
    assert (later_key.name, later_key.intervals) == ("custom", [1, 1, 1, 1, 2])
    assert load_spec(UNIFS, ["model.llm.hidden_size=64", "model=micro"]).model.llm.hidden_size == 32
    assert load_spec(UNIFS, ["model=micro", "model.llm.hidden_size=64"]).model.llm.hidden_size == 64
    assert load_spec(UNIFS, ["schedule=ratio_4x", "schedule=ratio_8x"]).schedule.intervals == [1, 1, 2, 4, 8]


def test_a_switch_keeps_the_spec_files_own_keys_on_top(exp):
    write(exp / "schedule" / "slow.yaml", {"schedule": {"name": "slow", "intervals": [1, 1, 1, 1, 4]}, "train": {"lr": 0.1}})
    spec_file = write(exp / "e.yaml", {"defaults": [{"model": "tiny"}], "train": {"lr": 0.5}})
    assert load_spec(spec_file, ["train.lr=0.2", "schedule=slow"]).train.lr == 0.1  # the later switch wins
    listed = write(exp / "l.yaml", {"defaults": [{"model": "tiny"}, {"schedule": "slow"}], "train": {"lr": 0.5}})
    assert load_spec(listed, ["schedule=slow"]).train.lr == 0.5  # switched in place: the file's key stays


@pytest.mark.parametrize("choice", ["../model/micro", "sub/ratio_4x", "..", ".hidden", "/etc/passwd"])
def test_a_choice_must_name_a_file_inside_its_group(choice, exp):
    with pytest.raises(SpecError, match=rf"override schedule={re.escape(choice)}: choice .* of group 'schedule' "
                                        r"must name a file inside schedule/, not a path; choices are: .*ratio_16x"):
        load_spec(UNIFS, [f"schedule={choice}"])
    with pytest.raises(SpecError, match=r"e\.yaml: defaults: choice .* must name a file inside model/"):
        load_spec(write(exp / "e.yaml", {"defaults": [{"model": choice}]}))


def test_a_section_given_as_a_mapping_merges_into_it():
    spec, prov, _ = load_with_provenance(UNIFS, ["train={steps: 5, lr: 0.01}"])
    assert (spec.train.steps, spec.train.lr) == (5, 0.01)
    assert spec.train.snapshot_every == 1000  # set by experiments/unifs.yaml: kept, not dropped
    assert spec.model.llm.hidden_size == 128 and prov.source_of(("train", "steps")) == "override train={steps: 5, lr: 0.01}"
    sched = load_spec(UNIFS, ["schedule={intervals: [1, 1, 2, 2, 4]}"]).schedule
    assert (sched.name, sched.intervals) == ("custom", [1, 1, 2, 2, 4])  # no stale ratio_16x label
    assert load_spec(UNIFS, ["model={llm: {hidden_size: 64}}"]).model.llm.intermediate_size == 256  # deep, as files merge
    with pytest.raises(SpecError, match=r"unknown key 'train.setps'; did you mean 'train.steps'"):
        load_spec(UNIFS, ["train={setps: 5}"])
    with pytest.raises(SpecError, match=r"already sets 'train.snapshot_every'"):
        load_spec(UNIFS, ["+train={snapshot_every: 5}"])


def test_a_run_directory_is_where_it_lies_now(tmp_path):
    spec = load_spec(UNIFS, ["run.dir=runs/old-name"])
    write(tmp_path / "moved" / "config.yaml", dump_spec(spec))
    assert load_spec(tmp_path / "moved").run.dir == str(tmp_path / "moved")
    assert load_spec(tmp_path / "moved", ["run.dir=elsewhere"]).run.dir == "elsewhere"


# -- error paths ------------------------------------------------------------------------------

def test_unknown_key_from_file_names_file_and_suggests(exp):
    spec_file = write(exp / "e.yaml", {"defaults": [{"model": "tiny"}], "train": {"setps": 3}})
    with pytest.raises(SpecError, match=r"e\.yaml.*unknown key 'train.setps'; did you mean 'train.steps'"):
        load_spec(spec_file)


def test_unknown_key_in_group_file_names_group_file(exp):
    write(exp / "train" / "bad.yaml", {"train": {"lrr": 1.0}})
    spec_file = write(exp / "e.yaml", {"defaults": [{"model": "tiny"}, {"train": "bad"}]})
    with pytest.raises(SpecError, match=r"train/bad\.yaml.*'train.lrr'; did you mean 'train.lr'"):
        load_spec(spec_file)


def test_unknown_key_from_override():
    with pytest.raises(SpecError, match=r"override trainn.steps=5: unknown key 'trainn'; did you mean 'train'"):
        load_spec(UNIFS, ["trainn.steps=5"])
    with pytest.raises(SpecError, match=r"'model.llm.hiden_size'; did you mean 'model.llm.hidden_size'"):
        load_spec(UNIFS, ["model.llm.hiden_size=3"])


def test_wrong_type_names_expected_type():
    with pytest.raises(SpecError, match=r"override train.steps=abc: train.steps='abc': expected int, got str"):
        load_spec(UNIFS, ["train.steps=abc"])
    with pytest.raises(SpecError, match=r"expected bool"):
        load_spec(UNIFS, ["components.fsa=1"])
    with pytest.raises(SpecError, match=r"schedule.intervals.1='x': expected int"):
        load_spec(UNIFS, ["schedule.intervals=[1,x,4,8,16]"])
    with pytest.raises(SpecError, match=r"'train' is not a group .*write train.FIELD=value"):
        load_spec(UNIFS, ["train=fast"])
    with pytest.raises(SpecError, match=r"model.llm=5: expected LLMConfig, got int"):
        load_spec(UNIFS, ["model.llm=5"])
    with pytest.raises(SpecError, match=r"'model.llm.hidden_size' is a value, not a section"):
        load_spec(UNIFS, ["model.llm.hidden_size.x=5"])


def test_schedule_not_nested_or_wrong_length_is_refused_with_reason():
    with pytest.raises(SpecError, match=r"override schedule.intervals=.*not nested: 3 does not divide 4"):
        load_spec(UNIFS, ["schedule.intervals=[1,3,4,8,16]"])
    with pytest.raises(SpecError, match=r"has 4 entries but the model has 5 groups"):
        load_spec(UNIFS, ["schedule.intervals=[1,2,4,8]"])
    with pytest.raises(SpecError, match=r"not nested"):
        load_spec(UNIFS, ["eval.intervals=[1,2,3,6,12]"])
    with pytest.raises(SpecError, match=r"must be >= 1"):
        load_spec(UNIFS, ["schedule.intervals=[0,2,4,8,16]"])


def test_training_processes_must_split_the_batch():
    assert load_spec(UNIFS, ["train.processes=2", "train.trajectories_per_batch=4"]).train.processes == 2
    with pytest.raises(SpecError, match=r"train.trajectories_per_batch=3 does not split evenly over train.processes=2"):
        load_spec(UNIFS, ["train.processes=2", "train.trajectories_per_batch=3"])
    with pytest.raises(SpecError, match=r"train.processes=0: must be >= 1"):
        load_spec(UNIFS, ["train.processes=0"])


def test_a_run_saved_before_a_key_was_renamed_still_loads(tmp_path):
    saved = yaml.safe_load(dump_spec(load_spec(UNIFS, ["train.processes=2", "train.trajectories_per_batch=4"])))
    saved["train"]["gpus"] = saved["train"].pop("processes")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "config.yaml").write_text(yaml.safe_dump(saved))
    assert load_spec(tmp_path / "run").train.processes == 2  # what train.gpus was called
    (tmp_path / "exp.yaml").write_text("train:\n  gpus: 2\n")
    with pytest.raises(SpecError, match="unknown key 'train.gpus'"):  # a file being written is told the key
        load_spec(tmp_path / "exp.yaml")


def test_mls_weight_needs_mls_and_a_positive_weight():
    assert load_spec(UNIFS, ["components.mls_weight=0.1"]).components.mls_weight == 0.1
    assert training_hash(load_spec(UNIFS, ["components.mls_weight=1.0"])) == training_hash(load_spec(UNIFS))
    with pytest.raises(SpecError, match=r"components.mls_weight=0.0: must be > 0.*set components.mls=false"):
        load_spec(UNIFS, ["components.mls_weight=0"])
    with pytest.raises(SpecError, match=r"components.mls_weight=0.5: .*needs components.mls"):
        load_spec(UNIFS, ["components.mls=false", "components.mls_weight=0.5"])


def test_early_step_weighting_is_bounded():
    with pytest.raises(SpecError, match=r"data.early_steps=-1.*need early_steps >= 0 and early_weight > 0"):
        load_spec(UNIFS, ["data.early_steps=-1"])
    with pytest.raises(SpecError, match=r"data.early_weight=0.0"):
        load_spec(UNIFS, ["data.early_steps=4", "data.early_weight=0.0"])


def test_interval1_steps_set_the_first_training_intervals_to_one_and_are_bounded():
    spec = load_spec(UNIFS, ["train.interval1_steps=500"])
    assert spec.training_intervals(499) == [1] * 5 and spec.training_intervals(500) == [1, 2, 4, 8, 16]
    assert spec.training_intervals() == [1, 2, 4, 8, 16]  # what the policy is built with and inference uses
    assert load_spec(UNIFS).training_intervals(0) == [1, 2, 4, 8, 16]
    with pytest.raises(SpecError, match=r"train.interval1_steps=9000: must be in \[0, train.steps=8000\]"):
        load_spec(UNIFS, ["train.interval1_steps=9000"])


def test_ffr_phase_is_a_choice_left_out_of_the_hash_at_zero():
    assert training_hash(load_spec(UNIFS, ["train.ffr_phase=zero"])) == training_hash(load_spec(UNIFS))
    assert training_hash(load_spec(UNIFS, ["train.ffr_phase=sampled"])) != training_hash(load_spec(UNIFS))
    with pytest.raises(SpecError, match=r"train.ffr_phase='random': expected one of zero, sampled"):
        load_spec(UNIFS, ["train.ffr_phase=random"])


def test_film_input_and_init_are_film_knobs_left_out_of_the_hash_at_their_neutral_values():
    film = "experiments/unifs_lift_colors_film.yaml"
    assert training_hash(load_spec(film, ["model.film_input=layernorm"])) == training_hash(load_spec(film))
    assert training_hash(load_spec(film, ["model.film_input=centered"])) != training_hash(load_spec(film))
    with pytest.raises(SpecError, match=r"model.film_input='centred': expected layernorm or centered"):
        load_spec(film, ["model.film_input=centred"])
    with pytest.raises(SpecError, match=r"model.film_input='centered' needs model.instruction_film=true"):
        load_spec(UNIFS, ["model.film_input=centered"])
    assert training_hash(load_spec(film, ["model.film_init_std=0.0"])) == training_hash(load_spec(film))
    with pytest.raises(SpecError, match=r"model.film_init_std=0.01: must be >= 0, and > 0 only with model.instruction_film"):
        load_spec(UNIFS, ["model.film_init_std=0.01"])


def test_bad_files_and_choices(exp):
    with pytest.raises(SpecError, match=r"nope\.yaml: no such spec file"):
        load_spec(exp / "nope.yaml")
    bad = write(exp / "bad.yaml", "train: {steps: [1,\n")
    with pytest.raises(SpecError, match=r"bad\.yaml: invalid YAML"):
        load_spec(bad)
    with pytest.raises(SpecError, match=r"must be a mapping"):
        load_spec(write(exp / "list.yaml", "- 1\n- 2\n"))
    with pytest.raises(SpecError, match=r"defaults\[0\] must be one 'group: choice'"):
        load_spec(write(exp / "d.yaml", {"defaults": ["model"]}))
    with pytest.raises(SpecError, match=r"no choice 'huge' in group 'model'; choices are: .*tiny"):
        load_spec(write(exp / "c.yaml", {"defaults": [{"model": "huge"}]}))
    with pytest.raises(SpecError, match=r"unknown group 'modle'"):
        load_spec(write(exp / "g.yaml", {"defaults": [{"modle": "tiny"}]}))
    with pytest.raises(SpecError, match=r"'foo' is not a group"):
        load_spec(UNIFS, ["foo=bar"])
    with pytest.raises(SpecError, match=r"expected key=value"):
        load_spec(UNIFS, ["train.steps"])
    with pytest.raises(SpecError, match=r"no such schedule; choices are: .*ratio_16x"):
        load_spec(UNIFS, ["eval.schedule=ratio_3x"])
    with pytest.raises(SpecError, match=r"expected one of cosine, constant"):
        load_spec(UNIFS, ["train.lr_schedule=linear"])
    with pytest.raises(SpecError, match=r"train.ffr='lazy': expected one of sparse, dense"):
        load_spec(UNIFS, ["train.ffr=lazy"])


@pytest.mark.parametrize("args, rc, out, err", [
    (["schedule=ratio_128x"], 0, "intervals: [1, 8, 32, 64, 128]", ""),
    (["trainn.steps=5"], 2, "", "did you mean 'train'"),
    (["schedule.intervals=[1,3,4,8,16]"], 2, "", "not nested"),
    (["--explain", "train.steps=5"], 0, "set by: override train.steps=5", ""),
    (["schedule=../model/micro"], 2, "", "must name a file inside schedule/, not a path"),
])
def test_cli(args, rc, out, err):
    proc = run([PYTHON, "-m", "unifs.config", str(UNIFS), *args], timeout=120)
    assert proc.returncode == rc, proc.stderr
    assert out in proc.stdout and err in proc.stderr
    assert "Traceback" not in proc.stderr


# -- schema, saving, hashing ------------------------------------------------------------------

def test_every_field_has_a_one_line_doc():
    def walk(obj, prefix=""):
        for f in dataclasses.fields(obj):
            doc = field_doc(f)
            assert doc and "\n" not in doc, f"{prefix}{f.name} needs a one-line doc"
            value = getattr(obj, f.name)
            if dataclasses.is_dataclass(value):
                walk(value, prefix + f.name + ".")
    walk(Spec())


def test_explain_names_the_file_of_each_value(monkeypatch):
    monkeypatch.chdir(ROOT)  # files are named relative to the working directory when they lie below it
    spec, prov, _ = load_with_provenance(UNIFS, ["train.steps=5"])
    text = explain_spec(spec, prov)
    assert "model.llm.hidden_size = 128\n    set by: experiments/model/tiny.yaml" in text
    assert "components.fsa = True\n    set by: experiments/unifs.yaml" in text
    assert "train.lr = 0.0003\n    set by: schema default" in text
    # a file that opens a section sets only the keys it names
    assert "train.snapshot_every = 1000\n    set by: experiments/unifs.yaml" in text
    assert "train.warmup_steps = 100\n    set by: schema default" in text


def test_resolved_spec_round_trips_with_same_hash(tmp_path):
    spec = load_spec(UNIFS, ["train.steps=5", "eval.schedule=ratio_64x"])
    run = tmp_path / "run"
    write(run / "config.yaml", dump_spec(spec))
    again = load_spec(run)
    assert again == dataclasses.replace(spec, run=dataclasses.replace(spec.run, name=spec.run.name, dir=str(run)))
    assert training_hash(again) == training_hash(spec)
    assert load_spec(run, ["eval.schedule=ratio_8x"]).eval.intervals == [1, 1, 2, 4, 8]


def test_training_hash_ignores_eval_run_and_labels_but_not_training_fields():
    base = training_hash(load_spec(UNIFS))
    for ov in ["eval.episodes=3", "eval.schedule=ratio_128x", "run.dir=/tmp/elsewhere", "train.device=cpu",
               "train.log_every=1", "collect.workers=2", "eval.exec_horizon=4"]:
        assert training_hash(load_spec(UNIFS, [ov])) == base, ov
    for ov in ["train.steps=1", "components.mls=false", "schedule=ratio_32x", "model.llm.hidden_size=64",
               "task=stack", "data.samples_per_traj=8", "train.seed=1"]:
        assert training_hash(load_spec(UNIFS, [ov])) != base, ov
    assert training_hash(load_spec(UNIFS)) == base  # stable across loads
    diff = training_diff(load_spec(UNIFS), load_spec(UNIFS, ["train.steps=1", "eval.episodes=2"]))
    assert diff == ["train.steps: 8000 -> 1"]


def test_the_shipped_specs_keep_their_training_hashes(tmp_path):
    """Literal values: a new canonical form, or a knob added at a value that is not neutral, would
    rename every trained run (runs/<name>-<hash>/) without another test failing. Changing them is
    a decision (every existing run retrains), not a refresh of this test. Also from another working
    directory, through the command line."""
    for name, shipped in SHIPPED_HASHES.items():
        assert training_hash(load_spec(ROOT / "experiments" / f"{name}.yaml")) == shipped, name
    proc = run([PYTHON, "-m", "unifs.config", str(UNIFS), "--hash"], cwd=tmp_path, timeout=120)
    assert (proc.returncode, proc.stdout.strip()) == (0, SHIPPED_HASHES["unifs"]), proc.stderr


def test_shipped_experiments_compose():
    unifs, baseline = load_spec(UNIFS), load_spec(ROOT / "experiments/baseline.yaml")
    assert (unifs.components.fsa, unifs.components.lvi, unifs.components.mls) == (True, True, True)
    assert (baseline.components.fsa, baseline.components.lvi, baseline.components.mls) == (False, False, False)
    assert load_spec(UNIFS, ["model=paper"]).model.llm.num_layers == 24
    assert load_spec("unifs").run.name == "unifs"  # bare name found in experiments/


def test_the_suite_recipes_differ_from_each_other_only_in_the_components():
    """experiments/{unifs,baseline}_lift_colors.yaml: one recipe (the suite, its budget) for both rows."""
    unifs, baseline = (load_spec(ROOT / f"experiments/{n}_lift_colors.yaml") for n in ("unifs", "baseline"))
    assert (unifs.task.name, unifs.train.steps) == ("lift_colors", 14000)
    assert training_diff(unifs, baseline) == ["components.fsa: True -> False", "components.lvi: True -> False",
                                              "components.mls: True -> False"]


def test_debug_mode_shrinks_training_and_data_and_is_stable_on_reload(tmp_path):
    spec = load_spec(UNIFS, ["train.debug=true"])
    assert (spec.train.steps, spec.collect.episodes, spec.eval.episodes) == (4, 2, 2)
    from unifs.collect import dataset_paths

    assert dataset_paths(spec) == [Path("data/lift-debug-64px.hdf5")]  # never mixes with the full dataset
    suite = load_spec(UNIFS, ["train.debug=true", "task=lift_colors"])
    assert dataset_paths(suite) == [Path(f"data/lift_colors-debug-64px/lift_{c}_demo.hdf5") for c in ("red", "green", "blue")]
    write(tmp_path / "config.yaml", dump_spec(spec))
    assert training_hash(load_spec(tmp_path)) == training_hash(spec)


def test_a_knob_at_its_neutral_value_stays_out_of_the_training_hash():
    """collect.grasp_steps came after runs were trained: at 10 (the old fixed hold) it is not in
    the hash, so those runs keep their names; any other value is."""
    from unifs.config.hashing import training_fields

    old = load_spec(UNIFS, ["collect.grasp_steps=10"])
    assert "grasp_steps" not in training_fields(old)["collect"]
    assert training_fields(load_spec(UNIFS))["collect"]["grasp_steps"] == 0  # lift.yaml's setting
    assert training_hash(old) != training_hash(load_spec(UNIFS))


def test_default_demo_file_is_named_by_its_collect_settings():
    from unifs.collect import dataset_path

    base = dataset_path(load_spec(UNIFS))
    assert base.parent == Path("data") and base.name.startswith("lift-") and base.suffix == ".hdf5"
    assert dataset_path(load_spec(ROOT / "experiments/baseline.yaml")) == base  # same demos for both
    for ov in ["collect.noise=0.1", "collect.episodes=50", "collect.grasp_steps=10", "task.camera_size=32"]:
        assert dataset_path(load_spec(UNIFS, [ov])) != base, ov
    assert dataset_path(load_spec(UNIFS, ["collect.workers=2", "train.steps=3"])) == base
    assert dataset_path(load_spec(UNIFS, ["collect.out=x.hdf5"])) == Path("x.hdf5")
    with pytest.raises(SpecError, match="data.path='a.hdf5' and collect.out='b.hdf5' name different files"):
        load_spec(UNIFS, ["data.path=a.hdf5", "collect.out=b.hdf5"])
