"""The policy and the engine on a micro model: exactness, caching, LVI, MLS, shapes, loading."""
from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from model_helpers import micro_policy, micro_spec, single_thread, temporal_batch  # noqa: F401
from unifs.errors import SpecError
from unifs.model import InferenceEngine, Observation, build_policy
from unifs.model.refresh import Refresh, StepRecord

pytestmark = pytest.mark.usefixtures("single_thread")
VARIANTS = {"unifs": dict(fsa=True, lvi=True, mls=True), "fsa": dict(fsa=True, lvi=False, mls=False),
            "fsa_lvi": dict(fsa=True, lvi=True, mls=False)}


def step_through(engine: InferenceEngine, obs: Observation) -> torch.Tensor:
    engine.reset()
    return torch.stack([engine.step(obs[0, t]) for t in range(obs.leading_shape[1])])


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_engine_equals_ffr_training_forward(variant):
    """34 steps: past the slowest (16-step) group's second and third refreshes (t = 16, 32), so a
    cache that goes stale after its first block shows."""
    policy = micro_policy(**VARIANTS[variant])
    obs = temporal_batch(policy, k=34)
    with torch.no_grad():
        chunks = policy.forward_train(obs)[-1][0]
    stepped = step_through(InferenceEngine(policy, policy.intervals), obs)
    assert stepped.shape == (34, 8, 7)
    torch.testing.assert_close(stepped, chunks, rtol=0, atol=1e-5)
    # FFR is doing something: the cached answer differs from the uncached one at non-block-start steps
    with torch.no_grad():
        plain = policy.forward_train(obs, [1] * 5)[-1][0]
    assert (plain - chunks).abs().max() > 1e-4


def test_engine_equals_ffr_at_128x_past_the_slowest_groups_second_refresh():
    """Inference and training at a schedule other than the training one ([1, 8, 32, 64, 128]):
    136 steps cover the 128-step group's refresh at t = 128 and the steps after it."""
    intervals = [1, 8, 32, 64, 128]
    policy = micro_policy()
    obs = temporal_batch(policy, k=136)
    with torch.no_grad():
        chunks = policy.forward_train(obs, intervals)[-1][0]
    engine = InferenceEngine(policy, intervals)
    stepped = step_through(engine, obs)
    torch.testing.assert_close(stepped, chunks, rtol=0, atol=1e-5)
    assert [t for t, h in enumerate(engine.history) if 4 in h["groups_ran"]] == [0, 128]
    with torch.no_grad():  # the held groups matter: refreshing every step gives other actions
        plain = policy.forward_train(obs, [1] * 5)[-1][0]
    assert (plain[120:] - chunks[120:]).abs().max() > 1e-4


class PhasedRefresh(Refresh):
    """Group g runs at step 0 and wherever (t + phase) % n_g == 0: a fixed schedule whose step
    counter began `phase` steps into its blocks, every group computed fresh at the first step."""

    def __init__(self, policy, intervals: list[int], phase: int):
        self.phase = phase
        super().__init__(policy, intervals)

    def begin(self, t: int) -> list[int]:
        ran = [g for g, n in enumerate(self.intervals) if t == 0 or (t + self.phase) % n == 0]
        self.record = StepRecord(groups_ran=ran, why=["schedule"] * len(ran))
        return ran


@pytest.mark.parametrize("phase", [3, 11])
def test_engine_equals_ffr_training_forward_with_a_phase(phase):
    """train.ffr_phase=sampled trains what cached inference computes when the refreshes fall
    `phase` steps into the window: the engine with that schedule gives the same chunks."""
    policy = micro_policy()
    obs = temporal_batch(policy, k=34)
    with torch.no_grad():
        chunks = policy.forward_train(obs, phase=phase)[-1][0]
        unphased = policy.forward_train(obs)[-1][0]
    engine = InferenceEngine(policy, policy.intervals, refresh=PhasedRefresh(policy, policy.intervals, phase))
    stepped = step_through(engine, obs)
    torch.testing.assert_close(stepped, chunks, rtol=0, atol=1e-5)
    assert [t for t, h in enumerate(engine.history) if 4 in h["groups_ran"]] == [0, 16 - phase, 32 - phase]
    assert (unphased - chunks).abs().max() > 1e-4  # the phase moves the blocks


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_sparse_ffr_gives_dense_ffr_values_and_gradients_with_a_phase(variant):
    policy = micro_policy(**VARIANTS[variant])
    obs, target = temporal_batch(policy, b=2, k=12), torch.randn(2, 12, 8, 7)
    losses, grads = [], []
    for sparse in (False, True):
        policy.zero_grad()
        loss, _ = policy.loss(obs, target, sparse=sparse, phase=5)
        loss.backward()
        losses.append(loss.detach())
        grads.append({n: p.grad.clone() for n, p in policy.named_parameters() if p.grad is not None})
    torch.testing.assert_close(losses[1], losses[0], rtol=0, atol=1e-6)
    assert grads[0].keys() == grads[1].keys()
    for name in grads[0]:
        torch.testing.assert_close(grads[1][name], grads[0][name], rtol=1e-4, atol=1e-6, msg=name)


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_sparse_ffr_gives_dense_ffr_values_and_gradients(variant):
    """Running each cached unit at its block starts only is Algorithm 2 without the thrown-away
    work: same chunks, same loss, same gradient of every parameter (K' = 12 leaves the 8- and
    16-intervals a partial last block)."""
    policy = micro_policy(**VARIANTS[variant])
    obs, target = temporal_batch(policy, b=2, k=12), torch.randn(2, 12, 8, 7)
    grads = []
    for sparse in (False, True):
        policy.zero_grad()
        loss, _ = policy.loss(obs, target, sparse=sparse)
        loss.backward()
        grads.append({n: p.grad.clone() for n, p in policy.named_parameters() if p.grad is not None})
        if not sparse:
            dense_loss = loss.detach()
    torch.testing.assert_close(loss.detach(), dense_loss, rtol=0, atol=1e-6)
    assert grads[0].keys() == grads[1].keys()
    for name in grads[0]:
        torch.testing.assert_close(grads[1][name], grads[0][name], rtol=1e-4, atol=1e-6, msg=name)


def test_every_interval_one_equals_the_plain_forward():
    policy = micro_policy()
    obs = temporal_batch(policy, k=6)
    ones = [1] * 5
    with torch.no_grad():
        ffr_ones = policy.forward_train(obs, ones)[-1][0]
        plain = torch.cat([policy.forward_train(obs[:, t : t + 1], ones)[-1][0] for t in range(6)])
    stepped = step_through(InferenceEngine(policy, ones), obs)
    torch.testing.assert_close(ffr_ones, plain, rtol=0, atol=1e-5)
    torch.testing.assert_close(stepped, plain, rtol=0, atol=1e-5)


def test_fsa_off_means_every_interval_one():
    spec = micro_spec(fsa=False)
    assert spec.training_intervals() == [1] * 5 and spec.inference_intervals() == [1] * 5
    assert build_policy(spec).intervals == [1] * 5


def count_layer_calls(policy) -> dict[str, int]:
    counts: dict[str, int] = {}
    modules = {f"{n}.{i}": layer for n, t in policy.towers.items() for i, layer in enumerate(t.layers)}
    modules.update({f"llm.{i}": layer for i, layer in enumerate(policy.llm.layers)})
    modules.update({f"expert.{i}": block for i, block in enumerate(policy.expert.blocks)})
    for name, module in modules.items():
        counts[name] = 0
        module.register_forward_hook(lambda m, a, o, name=name: counts.__setitem__(name, counts[name] + 1))
    return counts


def test_cached_step_runs_only_the_due_groups():
    policy = micro_policy()
    counts = count_layer_calls(policy)
    obs = temporal_batch(policy, k=16)
    engine = InferenceEngine(policy, [1, 2, 4, 8, 16])
    step_through(engine, obs)
    assert [h["groups_ran"] for h in engine.history[:5]] == [[0, 1, 2, 3, 4], [0], [0, 1], [0], [0, 1, 2]]
    # towers [0, 0, 1, 2], LLM [2, 3, 4, 4]; expert with LVI reads llm.3, llm.2, llm.1, llm.0, vision.3, .2, .1
    runs = {0: 16, 1: 8, 2: 4, 3: 2, 4: 1}
    groups = {"dinov2": [0, 0, 1, 2], "siglip": [0, 0, 1, 2], "llm": [2, 3, 4, 4], "expert": [4, 4, 3, 2, 2, 1, 0]}
    expected = {f"{m}.{i}": runs[g] for m, gs in groups.items() for i, g in enumerate(gs)}
    assert counts == expected
    assert policy.schedule.expert_groups == groups["expert"]


def test_step_time_covers_the_whole_prediction():
    """history's ms runs from the observation to the chunk: a delay in the unit loop and one in the
    decoding head both fall inside it, and it is never more than the call took; cpu_ms is CPU
    time, which sleeping does not use."""
    import time

    policy = micro_policy()
    engine = InferenceEngine(policy, policy.intervals)
    obs = temporal_batch(policy, k=1)[0, 0]

    def delayed(f):
        def wrapper(*args, **kwargs):
            time.sleep(0.03)
            return f(*args, **kwargs)
        return wrapper

    policy.run, policy.expert.decode = delayed(policy.run), delayed(policy.expert.decode)
    t0 = time.perf_counter()
    engine.step(obs)
    outside = (time.perf_counter() - t0) * 1e3
    record = engine.history[-1]
    assert 60 <= record["ms"] <= outside
    assert record["cpu_ms"] < record["ms"] - 50


def test_inference_may_use_another_nested_schedule():
    policy = micro_policy()
    obs = temporal_batch(policy, k=8)
    engine = InferenceEngine(policy, [1, 4, 8, 16, 32])
    step_through(engine, obs)
    assert [h["groups_ran"] for h in engine.history[:5]] == [[0, 1, 2, 3, 4], [0], [0], [0], [0, 1]]
    with pytest.raises(SpecError, match="not nested"):
        InferenceEngine(policy, [1, 3, 4, 8, 16])
    with pytest.raises(SpecError, match="groups"):
        InferenceEngine(policy, [1, 2, 4])


def test_without_lvi_the_expert_is_not_cached():
    policy = micro_policy(lvi=False)
    assert policy.schedule.expert_groups == [0] * 7
    assert [l.name for l in policy.schedule.expert_latents][0] == "vision.1"
    assert [l.name for l in micro_policy(lvi=True).schedule.expert_latents][0] == "llm.3"


def test_mls_averages_group_losses_and_off_takes_the_last():
    obs_policy = micro_policy(mls=True)
    obs = temporal_batch(obs_policy, b=2, k=4)
    target = torch.randn(2, 4, 8, 7)
    for mls in (True, False):
        policy = micro_policy(mls=mls)
        loss, levels = policy.loss(obs, target)
        chunks = policy.forward_train(obs)
        assert len(levels) == len(chunks) == 5  # K frequency runs of expert blocks
        manual = [torch.nn.functional.l1_loss(c, target) for c in chunks]
        expected = torch.stack(manual).mean() if mls else manual[-1]
        torch.testing.assert_close(loss, expected)
        torch.testing.assert_close(levels["level_4"], manual[-1])


def test_mls_weight_weighs_each_earlier_group_against_the_last():
    policy = micro_policy(mls=True)
    obs = temporal_batch(policy, b=2, k=4)
    target = torch.randn(2, 4, 8, 7)
    _, levels = policy.loss(obs, target)
    per_level = torch.stack(list(levels.values()))
    policy.mls_weight = 0.25
    loss, _ = policy.loss(obs, target)
    torch.testing.assert_close(loss, (0.25 * per_level[:-1].sum() + per_level[-1]) / (0.25 * 4 + 1))
    spec = micro_spec()
    spec.components.mls_weight = 0.25
    assert build_policy(spec).mls_weight == 0.25


def test_training_gradients_reach_every_part():
    policy = micro_policy()
    policy.train()
    obs = temporal_batch(policy, b=1, k=4)
    loss, _ = policy.loss(obs, torch.randn(1, 4, 8, 7))
    loss.backward()
    assert policy.expert.blocks[0].gate.grad is not None and policy.expert.blocks[0].gate.grad.abs() > 0
    assert [name for name, p in policy.named_parameters() if p.grad is None] == []
    for part in (policy.towers["dinov2"], policy.towers["siglip"], policy.llm, policy.expert):
        assert any(p.grad.abs().sum() > 0 for p in part.parameters())


def test_chunk_actions_differ_and_gate_starts_closed():
    policy = micro_policy()
    assert all(block.gate.item() == 0 for block in policy.expert.blocks)
    engine = InferenceEngine(policy, policy.intervals)
    chunk = engine.step(temporal_batch(policy, k=1)[0, 0])
    assert (chunk[0] - chunk[1:]).abs().amax() > 1e-4  # learned positions: the T actions are not identical


def test_a_closed_gate_starves_the_raw_path_and_gate_init_opens_it():
    """tanh(0) = 0 cuts the raw tokens' projections off from the loss (why the CPU default trains
    from model.expert.gate_init = 1); an open gate gives them gradient from the first step."""
    def raw_grad(gate_init: float) -> float:
        spec = micro_spec()
        spec.model.expert.gate_init = gate_init
        torch.manual_seed(0)
        policy = build_policy(spec)
        assert all(block.gate.item() == gate_init for block in policy.expert.blocks)
        loss, _ = policy.loss(temporal_batch(policy, b=1, k=4), torch.randn(1, 4, 8, 7))
        loss.backward()
        return sum(float(p.grad.abs().sum()) for b in policy.expert.blocks for p in b.kv_raw.parameters())

    assert raw_grad(0.0) == 0.0
    assert raw_grad(1.0) > 0.0


def test_last_hidden_exposes_every_layer():
    policy = micro_policy()
    engine = InferenceEngine(policy, policy.intervals)
    engine.step(temporal_batch(policy, k=1)[0, 0])
    hidden = engine.last_hidden
    for name in ["dinov2.3", "siglip.0", "vision.3", "llm.input", "llm.0", "llm.3", "expert.6"]:
        assert name in hidden
    assert not {"images", "proprio", "text_ids", "llm.mask", "llm.valid"} & set(hidden)
    # vision.L: both towers' patch tokens on channels, both cameras on tokens (2 cams x 4 patches)
    assert hidden["vision.3"].shape == (8, 64)
    # llm: [8 image tokens, 8 text tokens, 4 ActionQuery tokens]
    assert hidden["llm.2"].shape == (20, 32)


def test_pool_grid_averages_each_cameras_patch_blocks():
    from unifs.model.policy import pool_grid

    grid = torch.arange(2 * 16, dtype=torch.float32).reshape(1, 2 * 16, 1)  # 2 cameras, 4 x 4 patches, width 1
    pooled = pool_grid(grid, cams=2, factor=2)
    assert pooled.shape == (1, 8, 1)
    assert pooled[0, :4, 0].tolist() == [2.5, 4.5, 10.5, 12.5]  # camera 0: mean of each 2 x 2 block
    assert pooled[0, 4, 0].item() == 16 + 2.5
    assert pool_grid(grid, cams=2, factor=1) is grid


def test_pooled_llm_input_keeps_train_infer_exactness():
    spec = micro_spec()
    spec.model.llm_image_pool = 2  # 2 x 2 grid -> 1 token per camera in the LLM
    spec.validate()
    torch.manual_seed(0)
    policy = build_policy(spec)
    obs = temporal_batch(policy, k=8)
    with torch.no_grad():
        chunks = policy.forward_train(obs)[-1][0]
    engine = InferenceEngine(policy, policy.intervals)
    torch.testing.assert_close(step_through(engine, obs), chunks, rtol=0, atol=1e-5)
    assert engine.last_hidden["llm.2"].shape == (2 + 8 + 4, 32)  # [2 pooled image, 8 text, 4 queries]
    assert engine.last_hidden["vision.3"].shape == (8, 64)  # the expert still reads every patch
    spec.model.llm_image_pool = 3
    with pytest.raises(SpecError, match="llm_image_pool=3"):
        spec.validate()


def film_policy(seed: int = 0, film_input: str = "layernorm", text_tokens: int = 8):
    """The micro policy with instruction FiLM, its maps (and a centred input's running average)
    drawn at random: trained ones are not zero."""
    spec = micro_spec()
    spec.model.instruction_film, spec.model.film_input, spec.model.llm.max_text_tokens = True, film_input, text_tokens
    spec.validate()
    torch.manual_seed(seed)
    policy = build_policy(spec).eval()
    with torch.no_grad():
        for m in policy.film.maps.values():
            m.weight.normal_(std=0.3)
        if policy.film.centered:
            policy.film.text_average.normal_(std=0.05)
    return policy


@pytest.mark.parametrize("film_input", ["layernorm", "centered"])
def test_instruction_film_keeps_train_infer_exactness(film_input):
    policy = film_policy(film_input=film_input)
    obs = temporal_batch(policy, k=20)
    with torch.no_grad():
        chunks = policy.forward_train(obs)[-1][0]
    torch.testing.assert_close(step_through(InferenceEngine(policy, policy.intervals), obs), chunks, rtol=0, atol=1e-5)
    obs, target = temporal_batch(policy, b=2, k=12), torch.randn(2, 12, 8, 7)
    grads = []
    for sparse in (False, True):
        policy.zero_grad()
        policy.loss(obs, target, sparse=sparse)[0].backward()
        grads.append({n: p.grad.clone() for n, p in policy.named_parameters() if p.grad is not None})
    assert any(n.startswith("film.maps.") for n in grads[0]) and grads[0].keys() == grads[1].keys()
    for name in grads[0]:
        torch.testing.assert_close(grads[1][name], grads[0][name], rtol=1e-4, atol=1e-6, msg=name)


def test_instruction_film_makes_the_towers_depend_on_the_instruction():
    """Without FiLM a tower never sees the instruction (the LLM puts image tokens first, causally);
    with it, two instructions give two towers' outputs. Its maps start at zero: the identity."""
    def tower_out(policy, text):
        engine = InferenceEngine(policy, policy.intervals)
        engine.step(temporal_batch(policy, k=1, texts=[text])[0, 0])
        return engine.last_hidden["dinov2.3"]

    plain, filmed = micro_policy(), film_policy()
    torch.testing.assert_close(tower_out(plain, "lift red"), tower_out(plain, "lift blue"), rtol=0, atol=0)
    assert (tower_out(filmed, "lift red") - tower_out(filmed, "lift blue")).abs().max() > 1e-2
    spec = micro_spec()
    spec.model.instruction_film = True
    torch.manual_seed(0)
    untrained = build_policy(spec).eval()
    obs = temporal_batch(untrained, k=1)[0, 0]
    chunk = InferenceEngine(untrained, untrained.intervals).step(obs)
    untrained.film = None
    torch.testing.assert_close(InferenceEngine(untrained, untrained.intervals).step(obs), chunk, rtol=0, atol=0)
    spec.model.film_init_std = 0.05
    torch.manual_seed(0)
    drawn = build_policy(spec).eval()  # random maps: the instruction reaches the towers before any training
    assert (tower_out(drawn, "lift red") - tower_out(drawn, "lift blue")).abs().max() > 1e-2


def test_centered_film_input_reads_only_what_tells_instructions_apart():
    """Training forwards track the instructions' average mean embedding; less it, two instructions
    that share all but one word point opposite ways (layer-normed means: almost the same way). A
    sample's input never depends on its batch, and evaluation leaves the average alone."""
    texts = ["lift the red cube", "lift the green cube"]
    policy = film_policy(film_input="centered", text_tokens=24).train()
    film, ids = policy.film, policy.tokenize(texts)
    embeddings, valid = policy.llm.embed_tokens(ids), ids != policy.tokenizer.pad_id
    means = ((embeddings * valid[..., None]).sum(1) / valid.sum(1, keepdim=True)).detach()

    def cosine(v):
        return F.cosine_similarity(v[0], v[1], dim=0).item()

    with torch.no_grad():
        film.centered = False
        assert cosine(film.pooled(embeddings, valid)) > 0.8
        film.centered = True
    average = film.text_average.clone()
    alone = film.pooled(embeddings[:1], valid[:1])
    film.text_average.copy_(average)
    torch.testing.assert_close(film.pooled(embeddings, valid)[:1], alone, rtol=0, atol=0)

    film.text_average.zero_()
    film.text_batches.zero_()
    policy.loss(temporal_batch(policy, b=2, k=4, texts=texts), torch.randn(2, 4, 8, 7))[0].backward()
    assert int(film.text_batches) == 2  # one call per tower
    torch.testing.assert_close(film.text_average, means.mean(0))
    with torch.no_grad():
        assert cosine(film.pooled(embeddings, valid)) < -0.99
        tracked = film.text_average.clone()
        policy.forward_train(temporal_batch(policy, k=2))
    policy.eval().forward_train(temporal_batch(policy, k=2))
    torch.testing.assert_close(film.text_average, tracked, rtol=0, atol=0)


def test_film_separation_measures_the_film_inputs_and_scales():
    from unifs.evaluate.instruction_sensitivity import film_separation

    policy = film_policy(text_tokens=24)
    ids = policy.tokenize(["lift the red cube", "lift the green cube"])
    report = film_separation(policy, ids)
    pooled = policy.film.pooled(policy.llm.embed_tokens(ids), ids != policy.tokenizer.pad_id).detach()
    assert report["input_cosine"] == pytest.approx(F.cosine_similarity(pooled[0], pooled[1], dim=0).item(), abs=1e-4)
    for tower, m in policy.film.maps.items():
        gamma = m(pooled)[:, : m.out_features // 2].detach()
        assert report["scale"][tower]["task_part"] == pytest.approx((gamma[0] - gamma[1]).norm().item() / 2, abs=1e-3)
        assert report["scale"][tower]["shared"] == pytest.approx(gamma.mean(0).norm().item(), abs=1e-3)
    assert film_separation(micro_policy(), ids) is None


def test_one_tower_and_any_image_size():
    policy = micro_policy(one_tower=True)
    assert list(policy.towers) == ["dinov2"]
    obs = temporal_batch(policy, k=2, size=24)  # resized to 16 by the policy
    with torch.no_grad():
        chunks = policy.forward_train(obs)
    assert chunks[-1].shape == (1, 2, 8, 7)


def test_padding_is_not_attended():
    """What a padded instruction position holds never reaches the actions: not through the LLM's
    attention (the pads' embeddings changed: every LLM state at a real position stays the same)
    and not through the expert's raw attention over LLM latents, `llm.valid` (the pads' hidden
    states after the last LLM layer changed, which only the expert reads). The expert's gates are
    opened: at 0 (the micro default) its raw path adds nothing and could not show a leak."""
    policy = micro_policy()
    with torch.no_grad():
        for block in policy.expert.blocks:
            block.gate.fill_(1.0)
    obs = temporal_batch(policy, k=1, texts=["lift"])[0, 0]  # 4 bytes, then 4 pads
    pad = policy.tokenizer.pad_id
    images = 8  # the LLM sequence: [8 image tokens, 8 text tokens, 4 ActionQuery tokens]
    pads = images + torch.nonzero(obs.text_ids == pad).flatten()
    real = torch.ones(20, dtype=torch.bool)
    real[pads] = False
    assert pads.tolist() == [12, 13, 14, 15]

    def step() -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        engine = InferenceEngine(policy, policy.intervals)
        return engine.step(obs), engine.last_hidden

    base, hidden = step()
    noise = torch.randn(policy.llm.width, generator=torch.Generator().manual_seed(3))
    with torch.no_grad():
        policy.llm.embed_tokens.weight[pad] += 5 * noise
    chunk, changed = step()
    with torch.no_grad():
        policy.llm.embed_tokens.weight[pad] -= 5 * noise
    assert (changed["llm.input"][pads] - hidden["llm.input"][pads]).abs().min() > 0.1  # the pads do differ
    for layer in ("llm.0", "llm.1", "llm.2", "llm.3"):
        torch.testing.assert_close(changed[layer][real], hidden[layer][real], rtol=0, atol=1e-6, msg=layer)
    torch.testing.assert_close(chunk, base, rtol=0, atol=1e-6)

    def replace_after_last_layer(positions: torch.Tensor):
        def hook(module, args, out):
            h = out[0] if isinstance(out, tuple) else out
            h = h.clone()
            h[:, positions] = 5 * noise
            return (h, *out[1:]) if isinstance(out, tuple) else h
        return policy.llm.layers[-1].register_forward_hook(hook)

    handle = replace_after_last_layer(pads)
    chunk, changed = step()
    handle.remove()
    assert (changed["llm.3"][pads] - hidden["llm.3"][pads]).abs().min() > 0.1
    torch.testing.assert_close(chunk, base, rtol=0, atol=1e-6)
    handle = replace_after_last_layer(torch.tensor([11]))  # the last real text position: read, so it shows
    chunk, _ = step()
    handle.remove()
    assert (chunk - base).abs().max() > 1e-4
    short = Observation(obs.images, obs.proprio, policy.tokenize(["lifts"])[0])
    assert (InferenceEngine(policy, policy.intervals).step(short) - base).abs().max() > 1e-4


def test_byte_tokenizer_pads_and_truncates():
    policy = micro_policy()
    ids = policy.tokenize(["ab", "a much longer instruction"])
    assert ids.shape == (2, 8) and ids.dtype == torch.long
    assert ids[0].tolist() == [98, 99, 0, 0, 0, 0, 0, 0]
    assert int(ids.max()) < 300


def test_bad_model_configs_are_refused():
    spec = micro_spec()
    spec.model.siglip.patch_size = 4  # grids 2x2 vs 4x4: no per-patch concatenation
    with pytest.raises(SpecError, match="patch grids"):
        spec.validate()
    spec = micro_spec()
    spec.model.llm.vocab_size = 100
    with pytest.raises(SpecError, match="vocab_size"):
        spec.validate()
    spec = micro_spec()
    spec.model.dinov2.pos_init = "fourier"
    with pytest.raises(SpecError, match="model.dinov2.pos_init='fourier': expected random or sincos"):
        spec.validate()
    spec = micro_spec()
    spec.model.siglip.pos_init, spec.model.siglip.hidden_size, spec.model.siglip.num_heads = "sincos", 30, 2
    with pytest.raises(SpecError, match="model.siglip.pos_init=sincos needs hidden_size divisible by 4"):
        spec.validate()


def test_sincos_position_init_gives_every_patch_its_own_row_and_column_code():
    from unifs.model.vision import sincos_2d

    table = sincos_2d(4, 8)  # 4 x 4 grid, width 8: sin(row), cos(row), sin(col), cos(col) at 2 frequencies
    row, col = 2, 3
    r, c = torch.tensor(float(row)), torch.tensor(float(col))  # frequency 1 sits in columns 0, 2, 4, 6
    torch.testing.assert_close(table[row * 4 + col, [0, 2, 4, 6]], torch.stack([r.sin(), r.cos(), c.sin(), c.cos()]))
    assert torch.cdist(table, table).add(torch.eye(16)).min() > 0.1  # all 16 codes distinct
    spec = micro_spec()
    for tower in (spec.model.dinov2, spec.model.siglip):
        tower.pos_init = "sincos"
    policy = build_policy(spec)
    grid = spec.model.image_size // spec.model.dinov2.patch_size
    dino, siglip = policy.towers["dinov2"].embeddings, policy.towers["siglip"].embeddings
    torch.testing.assert_close(dino.position_embeddings[0, 1:], sincos_2d(grid, 32))
    assert dino.position_embeddings[0, 0].abs().max() == 0  # the CLS slot
    torch.testing.assert_close(siglip.position_embedding.weight, sincos_2d(grid, 32))
    assert dino.position_embeddings.requires_grad  # an initialisation: still learned


def test_grasp_head_adds_its_weighted_l1_and_its_gradient_reaches_the_instruction():
    """train.grasp_aux_weight: the loss is the action loss plus weight x L1(prediction, grasp point)
    at every position; the head's gradient reaches FiLM (the instruction's path into the image); at
    weight 0 there is no head and the loss is the action loss alone."""
    spec = micro_spec()
    spec.model.instruction_film = True
    spec.train.grasp_aux_weight = 0.5
    spec.validate()
    torch.manual_seed(0)
    policy = build_policy(spec).train()
    obs, target = temporal_batch(policy, b=2, k=4), torch.randn(2, 4, 8, 7)
    grasp = torch.randn(2, 3)
    loss, levels = policy.loss(obs, target, grasp=grasp)
    state = policy.train_state(obs)
    predicted = policy.grasp_prediction(state, (2, 4))
    by_hand = (predicted - grasp[:, None]).abs().mean()
    torch.testing.assert_close(levels["grasp"], by_hand)
    action = torch.stack([levels[k] for k in levels if k.startswith("level_")]).mean()
    torch.testing.assert_close(loss, action + 0.5 * by_hand)
    boosted, _ = policy.loss(obs, target, grasp=grasp, grasp_boost=3.0)  # train.grasp_aux_boost
    torch.testing.assert_close(boosted, action + 1.5 * by_hand)
    policy.zero_grad()
    levels["grasp"].backward()
    assert all(m.weight.grad.abs().sum() > 0 for m in policy.film.maps.values())
    counted = torch.tensor([[True, False, False, True], [False, False, False, False]])
    _, only = policy.loss(obs, target, grasp=grasp, grasp_counted=counted)
    error = (predicted - grasp[:, None]).abs().mean(-1)
    torch.testing.assert_close(only["grasp"], (error[0, 0] + error[0, 3]) / 2)
    _, none = policy.loss(obs, target, grasp=grasp, grasp_counted=torch.zeros(2, 4, dtype=torch.bool))
    assert none["grasp"].item() == 0
    with pytest.raises(ValueError, match="grasp head"):
        policy.loss(obs, target)
    plain = micro_policy()
    assert plain.grasp_head is None and not any(k.startswith("grasp") for k in plain.state_dict())
    loss0, levels0 = plain.loss(obs, target, grasp=grasp)
    assert "grasp" not in levels0 and torch.equal(loss0, plain.loss(obs, target)[0])


@pytest.mark.parametrize("key", ["grasp_aux_weight", "grasp_aux_frames", "grasp_aux_boost", "grasp_aux_boost_steps"])
def test_grasp_knobs_must_not_be_negative(key):
    spec = micro_spec()
    setattr(spec.train, key, -1)
    with pytest.raises(SpecError, match=f"train.{key}=-1"):
        spec.validate()


@pytest.mark.parametrize("knobs", [{"grasp_aux_boost": 4.0}, {"grasp_aux_boost": 4.0, "grasp_aux_boost_steps": 100}])
def test_a_grasp_boost_without_its_steps_or_its_loss_is_refused(knobs):
    spec = micro_spec()
    for key, value in knobs.items():
        setattr(spec.train, key, value)
    with pytest.raises(SpecError, match="train.grasp_aux_boost=4.0 boosts nothing"):
        spec.validate()


def test_boost_steps_without_a_boost_are_refused():
    """A boost of 1 for N steps trains as no boost does; accepting it would give one training two hashes."""
    spec = micro_spec()
    spec.train.grasp_aux_boost_steps = 100
    with pytest.raises(SpecError, match="train.grasp_aux_boost_steps=100 with train.grasp_aux_boost=1 boosts nothing"):
        spec.validate()
