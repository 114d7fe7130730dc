"""Real robosuite episodes: experts succeed, episodes are deterministic, observations are right."""
from __future__ import annotations

import numpy as np
import pytest

from unifs.config.task_schema import TaskConfig
from unifs.envs import make_env, make_expert
from unifs.envs.expert_rollout import expert_episode
from unifs.envs.experts import SETTLED
from unifs.envs.gl import choose_gl
from unifs.errors import SpecError

HORIZON = {"lift": 150, "stack": 250, "swap": 400, "lift_colors": 150}
_ENVS: dict = {}


def env_for(task: str):
    """One env per task for the whole module (making one takes seconds)."""
    if task not in _ENVS:
        _ENVS[task] = make_env(TaskConfig(name=task, horizon=HORIZON[task], camera_size=32))
    return _ENVS[task]


@pytest.fixture(scope="module", autouse=True)
def close_envs():
    yield
    for env in _ENVS.values():
        env.close()
    _ENVS.clear()


@pytest.mark.parametrize("task,seeds", [("lift", [0, 1, 2]), ("stack", [0, 1]), ("swap", [0, 1])])
def test_expert_succeeds(task, seeds):
    env = env_for(task)
    for seed in seeds:
        ep = expert_episode(env, seed, noise=0.05, record=False)
        assert ep.success, f"{task} expert failed on seed {seed} after {ep.steps} steps"


def test_expert_keeps_lifting_after_success_when_asked():
    env = env_for("lift")
    base = expert_episode(env, 3, noise=0.05, record=False)
    more = expert_episode(env, 3, noise=0.05, record=False, steps_after_success=6)
    assert more.success and more.steps == base.steps + 6
    np.testing.assert_array_equal(more.actions[: base.steps], base.actions)
    assert (more.actions[base.steps :, 2] > 0.5).all()  # the extra steps are the lift phase, z up


def still_grasp_frames(ep) -> int:
    """Frames of the first grasp (from the first closing action until the arm moves off) in which
    the fingers no longer move."""
    closing = np.flatnonzero(ep.actions[:, 6] > 0)[0]
    moving = np.abs(ep.actions[closing:, :3]).max(axis=1) >= 0.2
    end = closing + int(np.argmax(moving))  # the first frame that carries the object away
    fingers = ep.obs["gripper_states"][closing : end + 1]
    return int((np.abs(np.diff(fingers, axis=0)).max(axis=1) < SETTLED).sum())


@pytest.mark.parametrize("task", ["lift", "stack"])
def test_expert_lifts_once_the_fingers_stop(task):
    """grasp_steps=0 leaves at most one frame of a finished grasp held still (a fixed 10-step hold
    leaves 2 - 3: the fingers close in 7 - 8 steps)."""
    env = env_for(task)
    fixed = expert_episode(env, 4, noise=0.05, grasp_steps=10)
    settle = expert_episode(env, 4, noise=0.05, grasp_steps=0)
    assert fixed.success and settle.success
    assert still_grasp_frames(settle) <= 1 < still_grasp_frames(fixed)
    assert settle.steps < fixed.steps


def test_same_seed_same_episode():
    env = env_for("lift")
    a = expert_episode(env, 7, noise=0.05, record=False)
    expert_episode(env, 8, noise=0.05, record=False)  # something else in between
    b = expert_episode(env, 7, noise=0.05, record=False)
    assert a.steps == b.steps
    np.testing.assert_array_equal(a.actions, b.actions)
    c = expert_episode(env, 8, noise=0.05, record=False)
    assert c.steps != a.steps or not np.array_equal(c.actions, a.actions)


def test_swap_start_is_random_and_scene_deterministic():
    env = env_for("swap")
    starts = {}
    for seed in range(12):
        env.reset(seed, render=False)
        starts[seed] = (env.raw.start_zone, env.raw.start_slot, env.raw.cube_pos(0).round(6).tolist())
    assert {s[0] for s in starts.values()} == {(0, 1), (1, 0)}, "which cube starts in which zone must vary"
    env.reset(3, render=False)
    assert (env.raw.start_zone, env.raw.start_slot, env.raw.cube_pos(0).round(6).tolist()) == starts[3]


def test_observation_format():
    env = env_for("lift")
    obs = env.reset(0)
    for cam in ("agentview", "robot0_eye_in_hand"):
        assert obs[cam].shape == (32, 32, 3) and obs[cam].dtype == np.uint8
    assert obs["proprio"].shape == (8,) and obs["proprio"].dtype == np.float32
    np.testing.assert_allclose(obs["proprio"][:3], obs["ee_pos"], atol=1e-6)
    np.testing.assert_allclose(obs["proprio"][6:], obs["gripper_states"], atol=1e-6)
    assert obs["joint_states"].shape == (7,)
    # upright agentview: the (white) table fills the bottom rows, the robot and backdrop the top
    img = obs["agentview"].astype(float)
    assert img[-6:].mean() > img[:6].mean() + 30
    out, reward, done, info = env.step(np.zeros(7), render=False)
    assert out is None and not done and info["t"] == 1
    out, *_ = env.step(np.zeros(7), render=True)
    assert out["agentview"].shape == (32, 32, 3)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(6))


def test_render_quality_switch():
    env = env_for("lift")
    env.cfg.render_quality = "full"
    full = env.reset(0)["agentview"]
    env.cfg.render_quality = "fast"
    fast = env.reset(0)["agentview"]
    assert not np.array_equal(full, fast)  # reflections and shadows change pixels


def test_unknown_task_and_camera():
    with pytest.raises(SpecError, match="unknown task.*lift, stack, swap, lift_colors, libero_spatial"):
        make_env(TaskConfig(name="juggle"))
    env = env_for("lift")
    env.cfg.cameras = ["agentview", "wristcam"]
    try:
        with pytest.raises(SpecError, match="no camera 'wristcam'.*robot0_eye_in_hand"):
            env.check_cameras()
    finally:
        env.cfg.cameras = ["agentview", "robot0_eye_in_hand"]


def test_gl_choice(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "glx")
    assert choose_gl() == "glx"  # a user's choice is kept
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.setattr("unifs.envs.gl.has_nvidia_gpu", lambda: False)
    with pytest.warns(UserWarning, match="too late"):  # mujoco is imported in this process already
        assert choose_gl() == "osmesa"
    monkeypatch.delenv("MUJOCO_GL")
    monkeypatch.setattr("unifs.envs.gl.has_nvidia_gpu", lambda: True)
    with pytest.warns(UserWarning):
        assert choose_gl() == "egl"


def scene_at_the_wait(env, seed):
    """Run the swap expert to the moment both cubes sit in zone 1 and the arm is home again."""
    env.reset(seed, render=False)
    home = env.state()["ee_pos"].copy()
    expert = make_expert(env)
    for _ in range(250):
        env.step(expert.act(), render=False)
        in_zone1 = [env.raw.zone_of(env.raw.cube_pos(i)) for i in range(2)] == [1, 1]
        if in_zone1 and np.linalg.norm(env.state()["ee_pos"] - home) < 0.01:
            next_cube = env.raw.start_zone.index(1)  # the cube that was in zone 1 from the start moves next
            return env.raw.cube_pos(0)[:2], env.raw.cube_pos(1)[:2], next_cube
    raise AssertionError(f"seed {seed}: the expert never reached the ambiguous moment")


def test_swap_needs_memory():
    """Two episodes whose scenes at the wait are alike (each colour in the same slot, within 3 cm)
    but whose correct next cube differs: the observation alone does not decide the action."""
    env = env_for("swap")
    seen = []
    for seed in range(8):
        red, green, nxt = scene_at_the_wait(env, seed)
        for red2, green2, nxt2 in seen:
            if nxt != nxt2 and np.abs(red - red2).max() < 0.03 and np.abs(green - green2).max() < 0.03:
                return
        seen.append((red, green, nxt))
    raise AssertionError("no pair of alike scenes with different next cubes in seeds 0-7")


def run_to_the_wait_then_pick(env, seed, cube):
    """The swap expert up to the wait at home, then a pick-and-lift of `cube` (0 red, 1 green)."""
    scene_at_the_wait(env, seed)
    pick_and_lift(env, env.raw.cube_body_ids[cube])
    return env.milestones()


def pick_and_lift(env, body_id: int) -> None:
    """The expert's pick of the body `body_id`, then 8 cm straight up with the gripper closed."""
    from unifs.envs.experts import CLOSE, body, move, pick

    for action in pick(env, body(env, body_id), grasp_steps=0):
        env.step(action, render=False)  # the script reads the state after each step: run it lazily
    up = env.state()["ee_pos"] + np.array([0, 0, 0.08])
    for action in move(env, lambda: up, CLOSE, max_steps=30):
        env.step(action, render=False)


def test_swap_milestones_follow_the_episode():
    """The expert places the first cube and then lifts the other one ("correct"); lifting the first
    cube again at the same moment is the "wrong" memory decision; other tasks report no phases."""
    env = env_for("swap")
    ep = expert_episode(env, 0, noise=0.05, record=False)
    assert ep.success
    assert env.milestones()["first_placed"] and env.milestones()["second_pick"] == "correct"
    env.reset(1, render=False)
    first = env.raw.start_zone.index(0)
    got = run_to_the_wait_then_pick(env, 1, first)
    assert got["first_placed"] and got["second_pick"] == "wrong", got
    lift = env_for("lift")
    lift.reset(0, render=False)
    assert lift.milestones() == {}


def test_stack_milestones_count_the_red_cube_lifted_and_not_the_green():
    """The expert reaches, grasps and lifts the red cube before it stacks it; lifting the green cube
    instead is none of them."""
    env = env_for("stack")
    ep = expert_episode(env, 0, noise=0.05, record=False)
    got = env.milestones()
    assert ep.success and got["reached"] and got["grasped"] and 0 < got["lifted_step"] < ep.steps, (got, ep.steps)
    env.reset(0, render=False)
    pick_and_lift(env, env.raw.cubeB_body_id)
    green_height = env.raw.sim.data.body_xpos[env.raw.cubeB_body_id][2] - env.raw.table_offset[2]
    assert green_height > 0.06
    assert env.milestones() == {"reached": False, "grasped": False, "lifted": False, "lifted_step": None}


def test_a_detour_heads_for_the_decoy_cube_first_then_does_its_own_task():
    """collect.detour_steps: the first steps bring the gripper over the decoy (a cube the seed draws),
    and the episode still succeeds on its own task's cube. Lift has no decoy and refuses."""
    from unifs.envs.experts import decoy_of

    env = env_for("lift_colors")
    env.select(0)
    decoys = set()
    for seed in range(12):
        env.reset(seed, render=False)
        decoys.add(decoy_of(env, seed))
    assert decoys == {0, 1, 2}  # uniform over the scene's cubes, its own included
    seed = next(s for s in range(12) if decoy_of(env, s) != 0)  # a detour to another cube
    decoy = decoy_of(env, seed)
    straight = expert_episode(env, seed, noise=0.0, record=False, grasp_steps=0)
    ep = expert_episode(env, seed, noise=0.0, record=True, grasp_steps=0, detour_steps=8)
    assert ep.success and env.achieved() == 0 and ep.steps > straight.steps
    reached = ep.obs["ee_pos"][8][:2]  # after the 8 detour steps
    env.reset(seed, render=False)
    gaps = [np.linalg.norm(reached - env.raw.cube_pos(i)[:2]) for i in range(3)]
    assert int(np.argmin(gaps)) == decoy and gaps[decoy] < 0.06, gaps  # the others are >= 11 cm away
    with pytest.raises(SpecError, match="collect.detour_steps=4: task lift has no cubes to detour to"):
        expert_episode(env_for("lift"), 0, record=False, detour_steps=4)


def test_lift_colors_tasks_share_one_scene_and_only_the_instruction_differs():
    """The scene of a seed is the same whatever the selected task; each task's expert lifts its own
    cube, which `achieved` reports (the others stay on the table); over seeds every colour visits
    every slot."""
    env = env_for("lift_colors")
    assert [env.task_name, env.instruction] == ["lift_red", "lift the red cube"]
    slots = set()
    for seed in (0, 1):
        scenes = []
        for k, colour in enumerate(("red", "green", "blue")):
            env.select(k)
            assert env.instruction == f"lift the {colour} cube" and env.task_name == f"lift_{colour}"
            env.reset(seed, render=False)
            scenes.append(env.sim_state())
            assert env.achieved() is None and not env.success()
            ep = expert_episode(env, seed, noise=0.05, record=False, grasp_steps=0)
            assert ep.success and env.achieved() == k, (seed, k, ep.steps)
            assert [env.raw.lifted(i) for i in range(3)] == [i == k for i in range(3)]
        assert all(np.array_equal(scenes[0], other) for other in scenes[1:])
    for seed in range(12):
        env.reset(seed, render=False)
        slots.add(env.raw.slots)
        centres = np.stack([env.raw.cube_pos(i)[:2] for i in range(3)])
        gaps = [np.linalg.norm(centres[i] - centres[j]) for i in range(3) for j in range(i)]
        assert min(gaps) > 0.11
    assert len(slots) >= 4  # colour orders vary (6 in all)
    env.select(0)
    with pytest.raises(SpecError, match="suite tasks 0 to 2, not 3"):
        env.select(3)
    with pytest.raises(SpecError, match="suite tasks 0 to 0, not 1"):
        env_for("lift").select(1)
