"""HDF5 layout, LIBERO files, normalisation, the temporal batch sampler and loader (no simulator)."""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest

from unifs.data import (ActionNormalizer, DemoDataset, TemporalBatchLoader, TemporalBatchSampler, load_normalizer,
                        obs_key, temporal_indices)
from unifs.data.layout import UPRIGHT, write_episode
from unifs.data.sampler import sample_window
from unifs.envs.expert_rollout import ExpertEpisode
from unifs.errors import SpecError

CAMS = ["agentview", "robot0_eye_in_hand"]


def fake_episode(T: int, seed: int = 0, size: int = 8) -> ExpertEpisode:
    rng = np.random.default_rng(seed)
    obs = {cam: rng.integers(0, 255, (T, size, size, 3), dtype=np.uint8) for cam in CAMS}
    obs.update(ee_pos=rng.normal(size=(T, 3)), ee_ori=rng.normal(size=(T, 3)),
               gripper_states=rng.normal(size=(T, 2)), joint_states=rng.normal(size=(T, 7)))
    actions = np.clip(rng.normal(0, 0.5, (T, 7)), -1, 1)
    actions[:, 6] = np.sign(actions[:, 6])
    return ExpertEpisode(seed=seed, success=True, steps=T, actions=actions, obs=obs, states=rng.normal(size=(T, 20)),
                   rewards=np.zeros(T))


def write_unifs(path, lengths, instruction: str = "lift the red cube", seed: int = 0) -> list[ExpertEpisode]:
    eps = [fake_episode(T, seed + i) for i, T in enumerate(lengths)]
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        for i, ep in enumerate(eps):
            write_episode(data.create_group(f"demo_{i}"), ep, CAMS)
        data.attrs["problem_info"] = json.dumps({"language_instruction": instruction})
        data.attrs["macros_image_convention"] = UPRIGHT
    return eps


def write_libero(path, lengths, size=16, instruction: str = "pick up the black bowl", seed: int = 1) -> list[dict]:
    """A file in LIBERO's exact layout (scripts/create_dataset.py): attrs, keys, dtypes, bottom-up images."""
    rng = np.random.default_rng(seed)
    demos = []
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        data.attrs.update(env_name="Libero_Tabletop_Manipulation", bddl_file_name="x.bddl", tag="libero-v1",
                          macros_image_convention="opengl", num_demos=len(lengths), total=sum(lengths),
                          env_args=json.dumps({"type": 1, "env_name": "Libero_Tabletop_Manipulation", "env_kwargs": {}}),
                          problem_info=json.dumps({"problem_name": "libero_tabletop_manipulation",
                                                   "domain_name": "robosuite",
                                                   "language_instruction": instruction}))
        for i, T in enumerate(lengths):
            g = data.create_group(f"demo_{i}")
            d = {"img": rng.integers(0, 255, (T, size, size, 3), dtype=np.uint8),
                 "ee_pos": rng.normal(size=(T, 3)), "ee_ori": rng.normal(size=(T, 3)),
                 "gripper": rng.normal(size=(T, 2)), "actions": rng.uniform(-1, 1, (T, 7))}
            g.attrs.update(num_samples=T, model_file="<mujoco/>", init_state=rng.normal(size=92))
            for k in ("states", "robot_states"):
                g.create_dataset(k, data=rng.normal(size=(T, 92 if k == "states" else 9)))
            g.create_dataset("actions", data=d["actions"])
            g.create_dataset("rewards", data=np.zeros(T, np.uint8))
            g.create_dataset("dones", data=np.zeros(T, np.uint8))
            obs = g.create_group("obs")
            # stored as MuJoCo renders; the policy sees them turned 180 degrees (LIBERO's protocol)
            obs.create_dataset("agentview_rgb", data=d["img"][:, ::-1, ::-1])
            obs.create_dataset("eye_in_hand_rgb", data=d["img"][:, ::-1, ::-1])
            obs.create_dataset("ee_pos", data=d["ee_pos"])
            obs.create_dataset("ee_ori", data=d["ee_ori"])
            obs.create_dataset("ee_states", data=np.concatenate([d["ee_pos"], d["ee_ori"]], 1))
            obs.create_dataset("gripper_states", data=d["gripper"])
            obs.create_dataset("joint_states", data=rng.normal(size=(T, 7)))
            demos.append(d)
    return demos


def test_obs_keys():
    assert obs_key("agentview") == "agentview_rgb"
    assert obs_key("robot0_eye_in_hand") == "eye_in_hand_rgb"


def test_layout_round_trip(tmp_path):
    path = tmp_path / "demos.hdf5"
    eps = write_unifs(path, [12, 5])
    ds = DemoDataset(path, CAMS)
    assert len(ds) == 2 and ds.lengths == [12, 5] and ds.instruction == "lift the red cube"
    steps = np.array([0, 3, 3, 11])
    imgs = ds.images(0, steps)
    assert imgs.shape == (4, 2, 8, 8, 3) and imgs.dtype == np.uint8
    np.testing.assert_array_equal(imgs[:, 1], eps[0].obs["robot0_eye_in_hand"][steps])
    proprio = np.concatenate([eps[1].obs[k] for k in ("ee_pos", "ee_ori", "gripper_states")], 1).astype(np.float32)
    np.testing.assert_array_equal(ds.proprio(1, np.arange(5)), proprio)
    with h5py.File(path) as f:
        assert f["data/demo_1"].attrs["num_samples"] == 5
        assert f["data/demo_1/obs/ee_states"].shape == (5, 6)
        assert f["data/demo_1/dones"][-1] == 1


def test_libero_file_loads(tmp_path):
    path = tmp_path / "libero.hdf5"
    demos = write_libero(path, [20, 9, 14])
    ds = DemoDataset(path, CAMS, num_demos=2)
    assert len(ds) == 2 and ds.instruction == "pick up the black bowl"
    np.testing.assert_array_equal(ds.images(1, np.array([2, 4]))[:, 0], demos[1]["img"][[2, 4]])  # turned back 180 degrees
    np.testing.assert_allclose(ds.proprio(0, np.arange(20))[:, 3:6], demos[0]["ee_ori"], rtol=1e-6)
    norm = load_normalizer(path)  # no stored stats: computed from the actions
    assert norm.q01.shape == (7,) and not norm.mask[6]


def test_image_cache_matches_lazy_reads(tmp_path):
    path = tmp_path / "demos.hdf5"
    write_unifs(path, [10, 7])
    lazy, cached = DemoDataset(path, CAMS), DemoDataset(path, CAMS, cache_images_mb=1)
    assert cached._cache is not None and lazy._cache is None
    steps = np.array([1, 1, 6])
    np.testing.assert_array_equal(lazy.images(1, steps), cached.images(1, steps))


def rewritten(src, dst, change=None) -> None:
    """`src` copied object by object into `dst`, in reverse order and gzip-compressed (other bytes,
    the same contents); `change(name, value)` may alter a dataset's value on the way."""
    with h5py.File(src) as f, h5py.File(dst, "w") as g:
        names = []
        f.visit(names.append)
        for name in reversed(names):
            obj = f[name]
            if isinstance(obj, h5py.Dataset):
                value = obj[()] if change is None else change(name, obj[()])
                g.create_dataset(name, data=value, compression="gzip")
            else:
                g.require_group(name)
            g[name].attrs.update(obj.attrs)
        g.attrs.update(f.attrs)


def test_content_digest_is_the_demos_not_the_bytes(tmp_path):
    from unifs.data.digest import content_digest

    write_unifs(tmp_path / "a.hdf5", [12, 5])
    rewritten(tmp_path / "a.hdf5", tmp_path / "same.hdf5")
    assert (tmp_path / "a.hdf5").read_bytes() != (tmp_path / "same.hdf5").read_bytes()
    assert content_digest(tmp_path / "same.hdf5") == content_digest(tmp_path / "a.hdf5")

    def nudge(name, value):  # one action of one demo, by the smallest step a float64 takes
        if name == "data/demo_1/actions":
            value = value.copy()
            value[3, 0] = np.nextafter(value[3, 0], 2.0)
        return value

    rewritten(tmp_path / "a.hdf5", tmp_path / "other.hdf5", nudge)
    assert content_digest(tmp_path / "other.hdf5") != content_digest(tmp_path / "a.hdf5")
    write_unifs(tmp_path / "b.hdf5", [12, 5], instruction="lift the blue cube")  # an attribute differs
    assert content_digest(tmp_path / "b.hdf5") != content_digest(tmp_path / "a.hdf5")


def test_bad_files(tmp_path):
    with pytest.raises(SpecError, match="missing.hdf5: no such demo file"):
        DemoDataset(tmp_path / "missing.hdf5", CAMS)
    junk = tmp_path / "junk.hdf5"
    junk.write_text("not hdf5")
    with pytest.raises(SpecError, match="junk.hdf5: not a readable HDF5"):
        DemoDataset(junk, CAMS)
    empty = tmp_path / "empty.hdf5"
    with h5py.File(empty, "w") as f:
        f.create_group("stuff")
    with pytest.raises(SpecError, match="no 'data' group"):
        DemoDataset(empty, CAMS)
    path = tmp_path / "demos.hdf5"
    write_unifs(path, [4])
    with pytest.raises(SpecError, match="no 'obs/frontview_rgb'.*agentview_rgb"):
        DemoDataset(path, ["frontview"])
    with pytest.raises(SpecError, match="only 1 demos"):
        DemoDataset(path, CAMS, num_demos=3)
    with h5py.File(path, "a") as f:
        del f["data"].attrs["problem_info"]
    with pytest.raises(SpecError, match="language_instruction"):
        DemoDataset(path, CAMS)


def test_normalizer():
    rng = np.random.default_rng(0)
    acts = rng.uniform(-0.5, 0.8, (1000, 7))
    acts[:, 3:6] = 0.0  # a constant dimension
    acts[:, 6] = rng.choice([-1.0, 1.0], 1000)
    norm = ActionNormalizer.fit(acts)
    out = norm.normalize(acts)
    assert out.min() >= -1 and out.max() <= 1
    np.testing.assert_array_equal(out[:, 6], acts[:, 6])  # gripper as is
    np.testing.assert_array_equal(out[:, 3:6], 0)
    np.testing.assert_allclose(norm.normalize(norm.q01)[:3], -1, atol=1e-6)
    np.testing.assert_allclose(norm.normalize(norm.q99)[:3], 1, atol=1e-6)
    inside = acts[(out[:, :3].__abs__() < 1).all(1)]
    np.testing.assert_allclose(norm.unnormalize(norm.normalize(inside))[:, [0, 1, 2, 6]], inside[:, [0, 1, 2, 6]],
                               atol=1e-5)


def test_normalizer_without_clipping_keeps_the_tail():
    """data.clip_actions=false: a label beyond the 1st-99th percentile range is scaled, not cut, so
    the policy can learn it (and unnormalising gives it back)."""
    rng = np.random.default_rng(0)
    acts = rng.uniform(-0.2, 0.2, (1000, 7))
    acts[0, 1] = 0.6  # one fast sideways move, as at the start of a Lift demo far off the cube
    norm = ActionNormalizer.fit(acts)
    clipped, kept = norm.normalize(acts), norm.normalize(acts, clip=False)
    assert clipped[0, 1] == 1.0 and kept[0, 1] > 2.5
    np.testing.assert_array_equal(kept[1:][np.abs(kept[1:]) <= 1], clipped[1:][np.abs(kept[1:]) <= 1])
    np.testing.assert_allclose(norm.unnormalize(kept)[0, 1], 0.6, atol=1e-6)


def test_normalizer_json(tmp_path):
    norm = ActionNormalizer.fit(np.random.default_rng(0).normal(size=(50, 7)))
    norm.save(tmp_path / "stats.json")
    back = ActionNormalizer.load(tmp_path / "stats.json")
    np.testing.assert_array_equal(back.q99, norm.q99)
    (tmp_path / "bad.json").write_text('{"q01": [1]}')
    with pytest.raises(SpecError, match="bad.json"):
        ActionNormalizer.load(tmp_path / "bad.json")


def test_sampler_sorted_inside_one_window():
    rng = np.random.default_rng(0)
    for _ in range(300):
        T = int(rng.integers(16, 300))
        idx = temporal_indices(rng, T, window=128, samples=16)
        assert len(idx) == 16 and len(set(idx)) == 16
        assert np.all(np.diff(idx) > 0) and idx[0] >= 0 and idx[-1] < T
        assert idx[-1] - idx[0] < min(T, 128)


def test_sampler_pads_short_trajectories():
    idx = temporal_indices(np.random.default_rng(0), 5, window=128, samples=16)
    np.testing.assert_array_equal(idx, [0, 1, 2, 3, 4] + [4] * 11)
    idx = temporal_indices(np.random.default_rng(0), 50, window=6, samples=8)  # window shorter than K'
    assert len(idx) == 8 and np.all(np.diff(idx) >= 0) and idx[-1] == idx[-2] == idx[-3]
    assert len(set(idx)) == 6 and idx[-1] - idx[0] == 5


def test_every_window_start_reachable():
    rng = np.random.default_rng(0)
    starts = [sample_window(rng, 40, 16)[0] for _ in range(3000)]
    assert set(starts) == set(range(25))
    assert sample_window(rng, 10, 16) == (0, 10)


def test_sampler_seeded_and_resumable():
    a = TemporalBatchSampler([30, 8, 200, 64], window=32, samples_per_traj=8, trajectories_per_batch=3, seed=5)
    b = TemporalBatchSampler([30, 8, 200, 64], window=32, samples_per_traj=8, trajectories_per_batch=3, seed=5)
    for _ in range(3):
        ta, sa = a.sample()
        tb, sb = b.sample()
        np.testing.assert_array_equal(sa, sb)
        assert len(set(ta)) == 3
    state = a.state_dict()
    expected = [a.sample() for _ in range(2)]
    c = TemporalBatchSampler([30, 8, 200, 64], window=32, samples_per_traj=8, trajectories_per_batch=3, seed=99)
    c.load_state_dict(json.loads(json.dumps(state)))  # the state survives JSON (checkpoints)
    for (te, se), (tc, sc) in zip(expected, [c.sample() for _ in range(2)]):
        np.testing.assert_array_equal(te, tc)
        np.testing.assert_array_equal(se, sc)
    assert c.batches == 5


def test_sampler_draws_the_early_steps_more_often_and_is_unchanged_at_weight_one():
    def counts(**early):
        sampler = TemporalBatchSampler([40] * 4, window=128, samples_per_traj=8, trajectories_per_batch=2, seed=3, **early)
        c = np.zeros(40)
        for _ in range(500):
            steps = sampler.sample()[1]
            assert (np.diff(steps, axis=1) > 0).all()  # still sorted and without repeats
            np.add.at(c, steps.ravel(), 1)
        return c / 1000  # share of trajectories that drew each step

    plain, early = counts(), counts(early_steps=3, early_weight=6.0)
    assert plain[:3].mean() < 0.3 and early[:3].min() > 0.6 and early[3:].mean() < plain[3:].mean()
    neutral = TemporalBatchSampler([40, 25], window=16, samples_per_traj=8, trajectories_per_batch=2, seed=1,
                                   early_steps=3, early_weight=1.0)
    same = TemporalBatchSampler([40, 25], window=16, samples_per_traj=8, trajectories_per_batch=2, seed=1)
    for _ in range(20):  # weight 1 leaves the random stream, so every existing run, as it was
        for a, b in zip(neutral.sample(), same.sample()):
            np.testing.assert_array_equal(a, b)


def test_loader_batch_and_chunks(tmp_path):
    path = tmp_path / "demos.hdf5"
    eps = write_unifs(path, [20, 6, 11])
    ds = DemoDataset(path, CAMS)
    norm = ActionNormalizer.fit(np.concatenate([e.actions for e in eps]))
    sampler = TemporalBatchSampler(ds.lengths, window=16, samples_per_traj=8, trajectories_per_batch=2, seed=0)
    batch = TemporalBatchLoader(ds, sampler, norm, chunk_size=8).next_batch()
    assert batch["images"].shape == (2, 8, 2, 8, 8, 3) and batch["images"].dtype == np.uint8
    assert batch["proprio"].shape == (2, 8, 8) and batch["proprio"].dtype == np.float32
    assert batch["actions"].shape == (2, 8, 8, 7) and batch["actions"].dtype == np.float32
    assert batch["indices"].shape == (2, 8) and batch["instruction"] == ["lift the red cube"] * 2
    d, t = int(batch["demos"][0]), int(batch["indices"][0, 0])
    np.testing.assert_allclose(batch["actions"][0, 0, 0], norm.normalize(eps[d].actions[t]), atol=1e-6)
    chunk = ds.chunks(1, np.array([3, 5]), 8)  # T = 6: clamped at the last action
    np.testing.assert_array_equal(chunk[0, :3], eps[1].actions[3:6].astype(np.float32))
    np.testing.assert_array_equal(chunk[0, 3:], np.repeat(eps[1].actions[5:6].astype(np.float32), 5, 0))
    np.testing.assert_array_equal(chunk[1], np.repeat(eps[1].actions[5:6].astype(np.float32), 8, 0))


def test_random_shift_moves_each_trajectory_and_camera_as_one():
    from unifs.data.augment import edge_pad, random_shift

    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, size=(3, 4, 2, 16, 16, 3), dtype=np.uint8)
    assert np.array_equal(edge_pad(images, 3), np.pad(images, ((0, 0),) * 3 + ((3, 3), (3, 3), (0, 0)), mode="edge"))
    shifted = random_shift(images, np.random.default_rng(1), pad=2)
    assert shifted.shape == images.shape and shifted.dtype == np.uint8
    padded = np.pad(images, ((0, 0), (0, 0), (0, 0), (2, 2), (2, 2), (0, 0)), mode="edge")
    for b in range(3):
        for c in range(2):
            # one offset explains all K' samples of this trajectory and camera
            matches = [(dy, dx) for dy in range(5) for dx in range(5)
                       if np.array_equal(padded[b, :, c, dy : dy + 16, dx : dx + 16], shifted[b, :, c])]
            assert len(matches) == 1
    assert not np.array_equal(shifted, images)
    assert np.array_equal(random_shift(images, np.random.default_rng(1), pad=2), shifted)  # seeded
    assert random_shift(images, rng, pad=0) is images


def test_loader_keeps_the_action_tail_when_asked(tmp_path):
    path = tmp_path / "demos.hdf5"
    eps = write_unifs(path, [20, 6, 11])
    ds = DemoDataset(path, CAMS)
    acts = np.concatenate([e.actions for e in eps])
    norm = ActionNormalizer(np.quantile(acts, 0.25, 0), np.quantile(acts, 0.75, 0), np.arange(7) != 6)  # a narrow range
    batches = {}
    for clip in (True, False):
        sampler = TemporalBatchSampler(ds.lengths, window=16, samples_per_traj=8, trajectories_per_batch=2, seed=0)
        batches[clip] = TemporalBatchLoader(ds, sampler, norm, chunk_size=8, clip_actions=clip).next_batch()["actions"]
    assert np.abs(batches[True][..., :6]).max() <= 1 < np.abs(batches[False][..., :6]).max()


def files_spec(*extra):
    from unifs.config import load_spec

    return load_spec("unifs", ["data.num_demos=0", "task.camera_size=8", "data.samples_per_traj=4", "train.trajectories_per_batch=1",
                               "model.chunk_size=4", *extra])


def test_several_files_train_as_one_with_each_files_instruction(tmp_path):
    from unifs.data import DemoFiles, build_loader

    a, b = tmp_path / "a.hdf5", tmp_path / "b.hdf5"
    eps = write_unifs(a, [12, 9, 15], "lift the red cube") + write_unifs(b, [10], "lift the blue cube", seed=3)
    loader = build_loader(files_spec("train.trajectories_per_batch=3"), [a, b])
    ds = loader.dataset
    assert isinstance(ds, DemoFiles) and ds.lengths == [12, 9, 15, 10] and len(ds) == 4
    assert ds.instructions == ["lift the red cube", "lift the blue cube"] and [ds.task_of(i) for i in range(4)] == [0, 0, 0, 1]
    np.testing.assert_array_equal(ds.images(3, np.array([2])), DemoDataset(b, CAMS).images(0, np.array([2])))
    # one normaliser over the actions of every file
    both = ActionNormalizer.fit(np.concatenate([e.actions for e in eps]))
    np.testing.assert_allclose(loader.normalizer.q99, both.q99)
    assert not np.allclose(load_normalizer(a).q99, both.q99)
    for _ in range(5):
        batch = loader.next_batch()
        assert batch["tasks"].tolist() == [ds.task_of(d) for d in batch["demos"]]
        assert batch["instruction"] == [ds.instructions[t] for t in batch["tasks"]]
        d, t = int(batch["demos"][0]), batch["indices"][0]
        np.testing.assert_allclose(batch["actions"][0, :, 0], both.normalize(eps[d].actions[t], clip=loader.clip_actions), atol=1e-6)
    with pytest.raises(SpecError, match="different image shapes.*a.hdf5.*c.hdf5"):
        c = tmp_path / "c.hdf5"
        with h5py.File(c, "w") as f:
            data = f.create_group("data")
            ep = fake_episode(5, size=12)
            write_episode(data.create_group("demo_0"), ep, CAMS)
            data.attrs["problem_info"] = json.dumps({"language_instruction": "x"})
        build_loader(files_spec(), [a, c])


def test_tasks_sampled_by_demos_or_balanced(tmp_path):
    """Three demos of one task and one of another: by demos, the second task's trajectory comes in a
    quarter of the batches; balanced, in half of them."""
    from unifs.data import build_loader

    a, b = tmp_path / "a.hdf5", tmp_path / "b.hdf5"
    write_unifs(a, [6, 6, 6], "lift the red cube")
    write_unifs(b, [6], "lift the blue cube", seed=3)
    share = {}
    for sampling in ("demos", "balanced"):
        sampler = build_loader(files_spec(f"data.task_sampling={sampling}"), [a, b]).sampler
        share[sampling] = np.mean([sampler.sample()[0][0] == 3 for _ in range(2000)])
    assert abs(share["demos"] - 0.25) < 0.04 and abs(share["balanced"] - 0.5) < 0.04, share
    one = build_loader(files_spec("data.task_sampling=balanced"), [a]).sampler
    assert one.p is None  # one file: nothing to balance, the draws of a single-file run are unchanged


def test_grasp_point_is_the_end_effector_at_the_first_close():
    from unifs.data import grasp_point

    actions = np.zeros((6, 7))
    actions[:, 6] = [-1, -1, -1, 1, -1, 1]
    proprio = np.arange(48, dtype=np.float32).reshape(6, 8)
    np.testing.assert_array_equal(grasp_point(actions, proprio, "demo_0"), proprio[3, :3])
    actions[:, 6] = -1
    with pytest.raises(SpecError, match="demo_0: the gripper never closes.*train.grasp_aux_weight"):
        grasp_point(actions, proprio, "demo_0")


def test_loader_gives_each_trajectorys_scaled_grasp_point_when_asked(tmp_path):
    from unifs.data import GraspTargets, build_loader

    a, b = tmp_path / "a.hdf5", tmp_path / "b.hdf5"
    eps = write_unifs(a, [12, 9], "lift the red cube") + write_unifs(b, [10, 14], "lift the blue cube", seed=3)
    assert "grasp" not in build_loader(files_spec(), [a, b]).next_batch()  # off by default
    loader = build_loader(files_spec("train.trajectories_per_batch=2", "train.grasp_aux_weight=0.5"), [a, b])
    points = np.stack([e.obs["ee_pos"][np.flatnonzero(e.actions[:, 6] > 0)[0]] for e in eps])
    np.testing.assert_allclose(loader.grasp.points, points, atol=1e-6)
    for _ in range(3):
        batch = loader.next_batch()
        expected = (points[batch["demos"]] - points.mean(0)) / np.sqrt(points.var(0).sum())
        np.testing.assert_allclose(batch["grasp"], expected, atol=1e-5)
        assert batch["grasp"].dtype == np.float32
        assert batch["grasp_counted"].all()
    assert isinstance(loader.grasp, GraspTargets)
    early = build_loader(files_spec("train.trajectories_per_batch=2", "train.grasp_aux_weight=0.5",
                                    "train.grasp_aux_frames=3"), [a, b])
    for _ in range(3):
        batch = early.next_batch()
        np.testing.assert_array_equal(batch["grasp_counted"], batch["indices"] < 3)
