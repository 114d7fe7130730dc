"""Schema of the `model` section: vision towers, LLM, action expert, latent vectors."""
from __future__ import annotations

from dataclasses import dataclass

from unifs.errors import SpecError

from .fields import knob, section


@dataclass
class TowerConfig:
    """One vision tower (DINOv2 or SigLIP architecture from transformers)."""

    enabled: bool = knob(True, "use this tower; at least one tower must be enabled")
    hidden_size: int = knob(64, "width of the tower")
    num_layers: int = knob(4, "number of transformer layers")
    num_heads: int = knob(4, "attention heads per layer")
    intermediate_size: int = knob(128, "MLP width")
    patch_size: int = knob(8, "patch size in pixels (image_size must be a multiple)")
    layer_groups: list[int] = knob([0, 0, 1, 2], "frequency group of each layer (len = num_layers, non-decreasing)")
    pretrained_dir: str = knob("", "local directory to load weights from (from_pretrained); empty = random init")
    pos_init: str = knob("random", "position embeddings of a tower built from scratch: random (transformers' init) | "
                         "sincos (2D sine-cosine table, MAE-style; still learned); ignored with pretrained_dir",
                         neutral="random")
    stem: str = knob("patch", "pixels to tokens: patch (the ViT patch embedding, one linear map per patch) | conv "
                     "(half-size patches, GroupNorm, GELU, then a 3x3 stride-2 convolution to the same patch grid); "
                     "random init only", neutral="patch")
    stem_channels: int = knob(32, "channels of the conv stem's half-size patches; only with stem=conv", neutral=32)


@dataclass
class LLMConfig:
    """The language model (Qwen2 architecture from transformers)."""

    hidden_size: int = knob(64, "model width")
    num_layers: int = knob(4, "number of decoder layers")
    num_heads: int = knob(4, "query heads")
    num_kv_heads: int = knob(2, "key/value heads (grouped-query attention)")
    intermediate_size: int = knob(128, "MLP width")
    rope_theta: float = knob(1.0e6, "RoPE base")
    vocab_size: int = knob(512, "vocabulary size of the built-in byte tokenizer (ignored with pretrained_dir)")
    max_text_tokens: int = knob(32, "instruction tokens kept (padded/truncated)")
    layer_groups: list[int] = knob([2, 3, 4, 4], "frequency group of each layer (len = num_layers, non-decreasing)")
    pretrained_dir: str = knob("", "local Qwen2 checkpoint directory (weights and tokenizer); empty = random init")


@dataclass
class ExpertConfig:
    """The bridge-attention action expert."""

    num_heads: int = knob(4, "attention heads per expert block (width = llm.hidden_size)")
    intermediate_size: int = knob(128, "MLP width of an expert block")
    # VLA-Adapter opens the gate from 0 on pretrained backbones. From scratch a closed gate starves
    # the raw path: its projections get no gradient while tanh(gate) = 0, and the gate barely moves.
    gate_init: float = knob(0.0, "initial value of each block's raw-token gate parameter (the output is scaled by tanh of it)",
                            neutral=0.0)


@dataclass
class ModelConfig:
    """The whole policy."""

    name: str = knob("tiny", "label of this model configuration")
    image_size: int = knob(64, "square image side the vision towers consume, in pixels")
    dinov2: TowerConfig = section(TowerConfig, "DINOv2-architecture tower")
    siglip: TowerConfig = section(TowerConfig, "SigLIP-architecture tower")
    llm: LLMConfig = section(LLMConfig, "Qwen2-architecture LLM")
    expert: ExpertConfig = section(ExpertConfig, "action expert")
    latents: list[str] = knob(
        ["vision.1", "vision.2", "vision.3", "llm.0", "llm.1", "llm.2", "llm.3"],
        "latent vectors read by the expert, shallow to deep: 'vision.L' or 'llm.L' (one expert block each)",
    )
    llm_image_pool: int = knob(
        1, "average-pool each camera's patch grid by this factor before the LLM (the expert still reads "
        "the full grid from the vision latents); 1 = every patch, as in the paper",
    )
    instruction_film: bool = knob(
        False, "FiLM each vision tower's patch embedding with the instruction (its mean LLM token embedding), "
        "so the towers' features, which the LLM's causal order keeps text-blind, can depend on the task",
        neutral=False,
    )
    film_input: str = knob(
        "layernorm", "what the FiLM maps read of the instruction: layernorm = its mean token embedding, layer-normed "
        "| centered = that mean less its running average over training batches, then layer-normed (drops what all "
        "instructions share, which otherwise is most of each vector)",
        neutral="layernorm",
    )
    film_init_std: float = knob(
        0.0, "std of the FiLM maps' initial weights (their biases start at zero): 0 = zero maps, an untrained "
        "FiLM is the identity; > 0 = the towers' features depend on the instruction from the first step",
        neutral=0.0,
    )
    num_action_queries: int = knob(8, "learned ActionQuery tokens appended to the LLM input")
    chunk_size: int = knob(8, "actions predicted per chunk (T)")
    action_dim: int = knob(7, "action dimension (D)")
    proprio_dim: int = knob(8, "proprioception dimension")
    dropout: float = knob(0.0, "dropout in the action expert")
    attention: str = knob("sdpa", "attention kernel of all layers: sdpa | eager (both exact across batch sizes in fp32)")

    def towers(self) -> dict[str, TowerConfig]:
        return {n: t for n, t in (("dinov2", self.dinov2), ("siglip", self.siglip)) if t.enabled}

    def num_groups(self) -> int:
        groups = [g for t in self.towers().values() for g in t.layer_groups] + list(self.llm.layer_groups)
        return max(groups) + 1

    def validate(self, path: str = "model") -> None:
        towers = self.towers()
        if not towers:
            raise SpecError(f"{path}: at least one of dinov2.enabled / siglip.enabled must be true")
        depths = {t.num_layers for t in towers.values()}
        modules = {f"{path}.{n}": t for n, t in towers.items()}
        modules[f"{path}.llm"] = self.llm
        for name, m in modules.items():
            lg = m.layer_groups
            if len(lg) != m.num_layers:
                raise SpecError(f"{name}.layer_groups has {len(lg)} entries but num_layers is {m.num_layers}")
            if any(b < a for a, b in zip(lg, lg[1:])) or min(lg) < 0:
                raise SpecError(f"{name}.layer_groups must be non-negative and non-decreasing (deeper is slower), got {lg}")
        for n, t in towers.items():
            if t.pos_init not in ("random", "sincos"):
                raise SpecError(f"{path}.{n}.pos_init={t.pos_init!r}: expected random or sincos", f"{path}.{n}.pos_init")
            if t.pos_init == "sincos" and t.hidden_size % 4:
                raise SpecError(f"{path}.{n}.pos_init=sincos needs hidden_size divisible by 4 (sin and cos of row "
                                f"and column), got {t.hidden_size}", f"{path}.{n}.pos_init")
            if t.stem not in ("patch", "conv"):
                raise SpecError(f"{path}.{n}.stem={t.stem!r}: expected patch or conv", f"{path}.{n}.stem")
            if t.stem == "conv" and (t.pretrained_dir or t.patch_size % 2 or t.stem_channels < 1):
                raise SpecError(f"{path}.{n}.stem=conv needs an even patch_size (got {t.patch_size}), "
                                f"stem_channels >= 1 (got {t.stem_channels}) and no pretrained_dir (a checkpoint "
                                "brings its own patch embedding)", f"{path}.{n}.stem")
            if self.image_size % t.patch_size:
                raise SpecError(f"{path}.image_size={self.image_size} is not a multiple of {path}.{n}.patch_size={t.patch_size}")
        vision_depth = min(depths)
        for i, lat in enumerate(self.latents):
            src, _, layer = lat.partition(".")
            limit = {"vision": vision_depth, "llm": self.llm.num_layers}.get(src)
            if limit is None or not layer.isdigit() or not 0 <= int(layer) < limit:
                raise SpecError(
                    f"{path}.latents[{i}]={lat!r}: expected 'vision.L' (0 <= L < {vision_depth}) "
                    f"or 'llm.L' (0 <= L < {self.llm.num_layers})"
                )
        if not self.latents:
            raise SpecError(f"{path}.latents is empty: the expert needs at least one latent vector")
        self._validate_shapes(path)

    def _validate_shapes(self, path: str) -> None:
        grids = {n: self.image_size // t.patch_size for n, t in self.towers().items()}
        pool = self.llm_image_pool
        if pool < 1 or any(g % pool for g in grids.values()):
            raise SpecError(f"{path}.llm_image_pool={pool}: must be >= 1 and divide the patch grid side {sorted(set(grids.values()))}",
                            f"{path}.llm_image_pool")
        if len(set(grids.values())) > 1:
            raise SpecError(
                f"{path}: the towers' patch grids differ ({grids}); channel concatenation per patch needs "
                "the same image_size // patch_size for every enabled tower"
            )
        d = self.dinov2
        if d.enabled and not d.pretrained_dir and d.intermediate_size % d.hidden_size:
            raise SpecError(
                f"{path}.dinov2.intermediate_size={d.intermediate_size} must be a multiple of hidden_size={d.hidden_size} "
                "(transformers' Dinov2Config takes an integer mlp_ratio)"
            )
        widths = {f"{path}.{n}": (t.hidden_size, t.num_heads) for n, t in self.towers().items()}
        widths[f"{path}.llm"] = (self.llm.hidden_size, self.llm.num_heads)
        widths[f"{path}.expert"] = (self.llm.hidden_size, self.expert.num_heads)
        for name, (width, heads) in widths.items():
            if heads < 1 or width % heads:
                raise SpecError(f"{name}.num_heads={heads} does not divide the width {width}")
        if self.llm.num_kv_heads < 1 or self.llm.num_heads % self.llm.num_kv_heads:
            raise SpecError(f"{path}.llm.num_kv_heads={self.llm.num_kv_heads} does not divide num_heads={self.llm.num_heads}")
        if not self.llm.pretrained_dir and self.llm.vocab_size < 257:
            raise SpecError(f"{path}.llm.vocab_size={self.llm.vocab_size}: the byte tokenizer needs at least 257 ids")
        if self.attention not in ("sdpa", "eager"):
            raise SpecError(f"{path}.attention={self.attention!r}: expected sdpa or eager")
        if self.film_input not in ("layernorm", "centered"):
            raise SpecError(f"{path}.film_input={self.film_input!r}: expected layernorm or centered", f"{path}.film_input")
        if self.film_input != "layernorm" and not self.instruction_film:
            raise SpecError(f"{path}.film_input={self.film_input!r} needs {path}.instruction_film=true (without FiLM "
                            "nothing reads it)", f"{path}.film_input")
        if self.film_init_std < 0 or (self.film_init_std and not self.instruction_film):
            raise SpecError(f"{path}.film_init_std={self.film_init_std}: must be >= 0, and > 0 only with "
                            f"{path}.instruction_film=true", f"{path}.film_init_std")
        if self.num_action_queries < 1:
            raise SpecError(f"{path}.num_action_queries={self.num_action_queries}: must be >= 1")
