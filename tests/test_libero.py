"""LIBERO (the `libero` extra, which CI installs): env, protocol indexing, training on LIBERO's
HDF5 layout, untrained evaluation from a spec (LIBERO and Lift)."""
from __future__ import annotations

import json
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

from proc_helpers import PYTHON, child_env, run
from test_data import write_libero
from unifs.collect import dataset_paths, ensure_dataset, ensure_datasets
from unifs.config import load_spec
from unifs.config.task_schema import TaskConfig
from unifs.data import DemoDataset
from unifs.envs import protocol_of
from unifs.envs.libero_protocol import INIT_STATES_PER_TASK, NOOP_ACTION, SUITE_TASKS, TASKS_PER_SUITE, episode_slot
from unifs.envs.libero_setup import libero_paths, libero_root, prepare_libero
from unifs.errors import SpecError
from unifs.evaluate.__main__ import main as evaluate_main
from unifs.evaluate.runner import evaluate
from unifs.run_dirs import claim_run_dir
from unifs.train import loop

ROOT = Path(__file__).resolve().parents[1]
UNIFS = ROOT / "experiments/unifs.yaml"
SUITES = {"libero_spatial": 220, "libero_object": 280, "libero_goal": 300, "libero_10": 520}
MICRO = ["model=micro", "data.num_demos=0", "data.samples_per_traj=8", "train.trajectories_per_batch=2", "train.warmup_steps=1",
         "train.log_every=1", "train.device=cpu"]


@pytest.fixture(scope="module", autouse=True)
def libero_config(tmp_path_factory):
    """LIBERO's config file under a temporary directory, not ~/.cache (prepare_libero writes it where
    LIBERO_CONFIG_PATH points, for this process and the evaluation workers it starts); afterwards
    LIBERO_CONFIG_PATH is as it was."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("LIBERO_CONFIG_PATH", str(tmp_path_factory.mktemp("libero_config")))
        yield


@pytest.fixture(scope="module")
def env():
    """One LIBERO env for the module: a second one in the same process can render wrong images."""
    from unifs.envs import make_env

    made = make_env(TaskConfig(name="libero_spatial", camera_size=32, horizon=220), suite_task=0)
    yield made
    made.close()


def test_env_resets_to_fixed_initial_states_and_steps(env):
    first = env.reset(seed=0, init_state=0)
    assert env.t == 0 and first["agentview"].shape == (32, 32, 3) and first["proprio"].shape == (8,)
    assert env.instruction == "pick up the black bowl between the plate and the ramekin and place it on the plate"
    objects = env.sim_state()
    other = env.reset(seed=0, init_state=1)
    assert np.abs(env.sim_state() - objects).max() > 1e-3  # the objects start elsewhere
    assert np.abs(other["agentview"].astype(int) - first["agentview"]).mean() > 1.0
    again = env.reset(seed=0, init_state=0)
    np.testing.assert_array_equal(again["agentview"], first["agentview"])  # fixed state + seed = same scene
    for _ in range(3):
        obs, reward, done, info = env.step(np.array([0.5, 0, 0, 0, 0, 0, -1]), render=False)
    assert obs is None and env.t == 3 and not done and info == {"success": False, "t": 3}
    assert env.state()["ee_pos"][0] > again["ee_pos"][0]  # moved along +x
    with pytest.raises(ValueError, match="initial states 0 to 49"):
        env.reset(seed=0, init_state=50)


def test_the_first_observation_is_the_scene_ten_no_op_steps_on(env):
    """The protocol's 10 uncounted no-op steps after the fixed initial state let the objects settle.
    The first observation is that scene, image and state: not the initial state itself, whose
    objects are still moving, and neither 9 nor 11 steps on."""
    first = env.reset(seed=0, init_state=0)
    sim = env.sim

    def physics() -> np.ndarray:  # positions and velocities (not the clock)
        return np.concatenate([sim.data.qpos, sim.data.qvel])

    settled, speed = physics(), np.abs(sim.data.qvel).max()
    env.reseed(0)
    env.wrapper.reset()
    env.wrapper.set_init_state(env.init_states[0])
    scenes, images = [physics()], [env.render("agentview")]
    for _ in range(11):
        env.raw.step(NOOP_ACTION)
        scenes.append(physics())
        images.append(env.render("agentview"))
    np.testing.assert_array_equal(images[10], first["agentview"])
    np.testing.assert_allclose(scenes[10], settled, rtol=0, atol=1e-9)
    assert min(np.abs(scenes[k] - settled).max() for k in (0, 9, 11)) > 1e-4
    assert np.abs(images[0].astype(int) - first["agentview"]).mean() > 1.0  # the unsettled scene looks different
    assert np.abs(scenes[1][len(sim.data.qpos):]).max() > 0.1 > 0.01 > speed  # moving at first, at rest by then


def test_env_images_match_what_the_reader_gives_for_libero_files(env, tmp_path):
    """LIBERO stores renders as MuJoCo makes them; env and reader both turn them 180 degrees."""
    obs = env.reset(seed=0, init_state=2)
    path = tmp_path / "one.hdf5"
    write_libero(path, [3], size=32)
    with h5py.File(path, "a") as f:
        raw = obs["agentview"][::-1, ::-1]  # the turn is its own inverse
        f["data/demo_0/obs/agentview_rgb"][0] = raw
    ds = DemoDataset(path, ["agentview"])
    np.testing.assert_array_equal(ds.images(0, np.array([0]))[0, 0], obs["agentview"])


def test_episode_indexing_covers_every_task_and_initial_state_once():
    slots = [episode_slot(i) for i in range(TASKS_PER_SUITE * INIT_STATES_PER_TASK)]
    assert len(set(slots)) == 500 == len(slots)
    assert {t for t, _ in slots} == set(range(10)) and {s for _, s in slots} == set(range(50))
    assert [episode_slot(i) for i in range(50)][:12] == [(t, 0) for t in range(10)] + [(0, 1), (1, 1)]
    assert sorted(s for t, s in (episode_slot(i) for i in range(50)) if t == 3) == [0, 1, 2, 3, 4]
    protocol = protocol_of(TaskConfig(name="libero_goal", horizon=300))
    slots = protocol.episodes(23, 1000)
    assert [(s.task, s.init_state, s.seed) for s in slots[11:13]] == [(1, 1, 1011), (2, 1, 1012)]
    shards = protocol.shards(slots, workers=2)  # one process per task, whatever the workers
    assert [shard[0].task for shard in shards] == list(range(10)) and [s.index for s in shards[2]] == [2, 12, 22]
    assert protocol.wait_steps == 10 and protocol.max_steps(0) == 300 and protocol.chance_level is None


def test_the_table_of_suite_tasks_is_libero_s_own():
    """Training maps a suite's files to its tasks without importing LIBERO: by this table."""
    from unifs.envs.libero_env import load_suite

    for name, tasks in SUITE_TASKS.items():
        suite = load_suite(name)
        assert [(suite.get_task(k).name, suite.get_task(k).language) for k in range(suite.n_tasks)] == list(tasks)


def test_suite_specs_follow_the_protocol():
    for name, steps in SUITES.items():
        spec = load_spec(UNIFS, [f"task={name}"])
        assert (spec.task.name, spec.task.horizon, spec.task.camera_size) == (name, steps, 128)
        first = SUITE_TASKS[name][0][0]
        assert spec.eval.episodes == 500 and dataset_paths(spec)[0] == Path(f"data/libero/{name}/{first}_demo.hdf5")
        assert len(dataset_paths(spec)) == 10


def test_paper_specs_load_with_the_paper_settings():
    for name, steps in SUITES.items():
        spec = load_spec(ROOT / f"experiments/paper_{name}.yaml")
        assert (spec.model.name, spec.task.name, spec.task.horizon, spec.model.chunk_size) == ("paper", name, steps, 8)
        assert (spec.data.window, spec.data.samples_per_traj, spec.train.processes, spec.train.trajectories_per_batch) == (128, 16, 4, 4)
        assert (spec.train.lr, spec.train.lr_schedule, spec.eval.exec_horizon) == (1e-5, "constant", 8)
        assert spec.schedule.intervals == [1, 2, 4, 8, 16]


WATCH_LIBERO_IMPORT = textwrap.dedent("""
    import json, os, sys
    from pathlib import Path

    seen = {}

    class Watch:  # records what LIBERO_CONFIG_PATH holds at the moment libero.libero is imported
        def find_spec(self, name, path=None, target=None):
            if name == "libero.libero" and not seen:
                where = os.environ.get("LIBERO_CONFIG_PATH")
                config = Path(where, "config.yaml") if where else None
                seen.update(path=where, text=config.read_text() if config and config.is_file() else None)
            return None

    sys.meta_path.insert(0, Watch())
    from unifs.envs.libero_env import load_suite

    load_suite("libero_spatial")
    print(json.dumps(seen))
""")


def test_config_is_written_before_libero_is_imported(tmp_path, monkeypatch):
    """`import libero.libero` reads LIBERO_CONFIG_PATH/config.yaml, writing a default of its own
    where there is none. In a fresh process that loads a suite, unifs's file is there first."""
    config = tmp_path / "fresh"
    proc = run([PYTHON, "-c", WATCH_LIBERO_IMPORT], env=child_env(LIBERO_CONFIG_PATH=str(config)), timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    seen = json.loads(proc.stdout.strip().splitlines()[-1])
    assert seen["path"] == str(config) and seen["text"] is not None, seen
    assert __import__("yaml").safe_load(seen["text"]) == libero_paths(libero_root())
    monkeypatch.setenv("LIBERO_CONFIG_PATH", str(tmp_path / "cfg"))
    path = prepare_libero()
    written = __import__("yaml").safe_load(path.read_text())
    assert path == tmp_path / "cfg" / "config.yaml" and set(written) == {
        "benchmark_root", "bddl_files", "init_states", "datasets", "assets"}
    assert written == libero_paths(Path(written["benchmark_root"]))
    assert Path(written["assets"], "scenes").is_dir()


def test_no_demo_file_and_no_expert_is_a_clear_error(tmp_path):
    spec = load_spec(UNIFS, ["task=libero_goal", f"data.path={tmp_path}/missing.hdf5"])
    with pytest.raises(SpecError, match="missing.hdf5: no such demo file, and task libero_goal has no scripted expert.*set data.folder"):
        ensure_dataset(spec)
    folder = write_suite(tmp_path / "goal", "libero_goal", skip=3)
    spec = load_spec(ROOT / "experiments/unifs.yaml", ["task=libero_goal", f"data.folder={folder}", "task.camera_size=16"])
    with pytest.raises(SpecError, match="goal/open_the_top_drawer_and_put_the_bowl_inside_demo.hdf5: no such demo file"):
        ensure_datasets(spec)
    stove, bowl = (folder / f"{SUITE_TASKS['libero_goal'][k][0]}_demo.hdf5" for k in (7, 1))
    write_libero(folder / f"{SUITE_TASKS['libero_goal'][3][0]}_demo.hdf5", [4], size=16,
                 instruction=SUITE_TASKS["libero_goal"][3][1])
    stove.write_bytes(bowl.read_bytes())  # a file under another task's name
    with pytest.raises(SpecError, match="turn_on_the_stove_demo.hdf5: its problem_info says 'put the bowl on the stove', "
                                        "but suite task turn_on_the_stove is 'turn on the stove'"):
        ensure_datasets(spec)


def write_suite(folder: Path, suite: str, skip: int = -1, lengths=(6, 5)) -> Path:
    """A suite's folder as LIBERO distributes it: <task name>_demo.hdf5 with the task's instruction."""
    folder.mkdir(parents=True, exist_ok=True)
    for k, (name, language) in enumerate(SUITE_TASKS[suite]):
        if k != skip:
            write_libero(folder / f"{name}_demo.hdf5", list(lengths), size=16, instruction=language, seed=k)
    return folder


def test_a_whole_suite_trains_from_its_folder_each_sample_with_its_own_instruction(tmp_path):
    """The ten files of a LIBERO suite, in its layout, as one policy: every file's demos with the
    instruction of its own problem_info (ten different ones), one normaliser, every file in the hash."""
    import torch

    from unifs.config import training_hash
    from unifs.model import build_policy
    from unifs.train.batches import TrainingData
    from unifs.train.distributed import World

    folder = write_suite(tmp_path / "libero_spatial", "libero_spatial")
    args = ["task=libero_spatial", *MICRO, f"data.folder={folder}", "task.camera_size=16", "train.steps=2",
            "train.trajectories_per_batch=4", f"run.dir={tmp_path / 'run'}"]
    spec = load_spec(ROOT / "experiments/unifs.yaml", args)
    names = [name for name, _ in SUITE_TASKS["libero_spatial"]]
    assert dataset_paths(spec) == [folder / f"{n}_demo.hdf5" for n in names]
    assert training_hash(spec) != training_hash(load_spec(ROOT / "experiments/unifs.yaml", args + [
        f"data.folder={tmp_path}/other"]))
    run_dir = claim_run_dir(spec)
    policy = build_policy(spec)
    data = TrainingData(spec, run_dir, World(0, 1, torch.device("cpu")), policy.tokenize)
    assert data.loader.dataset.instructions == [lang for _, lang in SUITE_TASKS["libero_spatial"]]
    state = json.loads(json.dumps(data.state_dict()))
    seen = set()
    for _ in range(4):
        obs = data.next_batch().obs
        data.load_state_dict(state)
        batch = data.loader.next_batch()  # the same draw, with its trajectories' tasks
        state = data.state_dict()
        for b, task in enumerate(batch["tasks"]):
            expected = policy.tokenize([data.loader.dataset.instructions[task]])[0]
            assert (obs.text_ids[b] == expected).all()  # every sample of trajectory b, its own instruction
            seen.add(int(task))
    assert len(seen) > 1
    loop.train(spec, run_dir)
    assert (run_dir / "checkpoint.pt").is_file() and (run_dir / "normalization.json").is_file()
    # finding, checking and loading a suite's files needs no simulator (a GPU machine may have none)
    code = ("import sys; from unifs.collect import ensure_datasets; from unifs.config import load_spec; "
            "from unifs.data import build_loader; "
            f"spec = load_spec({str(ROOT / 'experiments/unifs.yaml')!r}, {args!r}); "
            "build_loader(spec, ensure_datasets(spec)).next_batch(); "
            "print(sorted(m for m in ('robosuite', 'mujoco', 'libero', 'torch') if m in sys.modules))")
    proc = run([PYTHON, "-c", code], timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "[]", proc.stderr[-2000:]


def test_training_on_a_libero_file(tmp_path):
    path = tmp_path / "libero.hdf5"
    write_libero(path, [20, 9, 14])
    spec = load_spec(UNIFS, ["task=libero_spatial", *MICRO, f"data.path={path}",
                                                       "task.camera_size=16", "train.steps=2", f"run.dir={tmp_path / 'run'}"])
    run_dir = claim_run_dir(spec)
    loop.train(spec, run_dir)
    assert (run_dir / "checkpoint.pt").is_file() and (run_dir / "normalization.json").is_file()


def test_untrained_evaluation_of_two_libero_tasks_writes_eval_json(tmp_path):
    """Two episodes: tasks 0 and 1 of the suite, each in a worker process of its own, one result per task."""
    spec = load_spec(UNIFS, ["task=libero_object", "model=micro", "task.camera_size=32", "eval.episodes=2",
                             "eval.workers=2", "eval.max_steps=8", "eval.untrained=true", "train.device=cpu"])
    out = evaluate(spec, tmp_path)
    report = json.loads((out / "eval.json").read_text())
    assert out == tmp_path / "eval" / "train-h8-untrained"
    assert report["untrained"] and report["weights"]["normalizer"] == "identity"
    assert report["task"] == "libero_object" and report["episodes"] == 2 and report["max_steps"] == 8
    tasks = ["pick_up_the_alphabet_soup_and_place_it_in_the_basket", "pick_up_the_cream_cheese_and_place_it_in_the_basket"]
    assert report["per_episode"] == [{"episode": i, "seed": 1000 + i, "success": False, "length": 8, "prediction_steps": 1,
                                      "task": task, "init_state": 0} for i, task in enumerate(tasks)]
    assert report["per_task"] == {task: {"success_rate": 0.0, "se": 0.0, "successes": 0, "episodes": 1} for task in tasks}
    assert report["mean_task_success_rate"] == report["success_rate"] == 0.0
    assert {"rpent-libero", "bddl", "mujoco", "robosuite"} <= set(report["versions"]) and report["seed"] == 1000
    assert report["protocol"]["wait_steps"] == 10 and report["protocol"]["image_turn_degrees"] == 180
    assert report["protocol"]["tasks"] == [name for name, _ in SUITE_TASKS["libero_object"]]
    assert {"latency_ms", "theoretical_speedup", "schedule", "components", "git_commit"} <= set(report)
    assert {p.name for p in out.iterdir()} >= {"eval.json", "latency.csv", "drift.npz", "trace.npz"}


def test_evaluate_cli_takes_a_spec_for_an_untrained_lift_policy(tmp_path, capsys):
    code = evaluate_main([str(UNIFS), "model=micro", "task.camera_size=16", "eval.episodes=1",
                          "eval.max_steps=16", f"run.dir={tmp_path}", "train.device=cpu"])
    (written,) = (tmp_path / "eval").glob("*-untrained/eval.json")
    report = json.loads(written.read_text())
    assert code == 0 and str(written) in capsys.readouterr().out
    assert report["untrained"] and report["task"] == "lift" and report["per_episode"][0]["length"] == 16
    assert set(report["versions"]) == {"torch", "robosuite", "mujoco"}
