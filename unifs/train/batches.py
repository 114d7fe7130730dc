"""Training data of this process: temporal batches as (Observation, normalised chunk targets).

The sampler draws the *global* batch (identical on every process, same seed); each process reads
only its own slice of trajectories, so the global batch is the same whatever the world size. The
demos are the spec's files (one, or one per task of a suite); each sample carries the token ids of
its own trajectory's instruction.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, NamedTuple

import torch

from unifs.collect import dataset_paths, ensure_datasets
from unifs.config import Spec
from unifs.data import build_loader
from unifs.data.digest import content_digest
from unifs.errors import SpecError
from unifs.model.inputs import Observation
from unifs.model.tokenizer import tokenised_alike
from unifs.run_dirs import NORMALIZATION
from unifs.train.distributed import World, barrier


class TrainBatch(NamedTuple):
    obs: Observation
    actions: torch.Tensor  # (b, K', chunk, 7) normalised targets
    grasp: torch.Tensor | None  # (b, 3) centred and scaled grasp points, with train.grasp_aux_weight > 0
    grasp_counted: torch.Tensor | None  # (b, K') bool: the samples where they count (train.grasp_aux_frames)


class TrainingData:
    def __init__(self, spec: Spec, run_dir: Path, world: World, tokenize: Callable[[list[str]], torch.Tensor]):
        per, rest = divmod(spec.train.trajectories_per_batch, world.size)
        if rest:
            raise SpecError(f"train.trajectories_per_batch={spec.train.trajectories_per_batch} does not split "
                            f"evenly over {world.size} processes", "train.trajectories_per_batch")
        if world.is_main:
            ensure_datasets(spec)  # collects the demos first when a file is missing
        barrier(world)
        paths = dataset_paths(spec)
        self.loader = build_loader(spec, paths)
        self.demo_digests: dict[str, str] = {}  # demo file -> content digest (the main process's record)
        if world.is_main:
            self.loader.normalizer.save(run_dir / NORMALIZATION)
            self.demo_digests = {str(p): content_digest(p) for p in paths}
        self.part = slice(world.rank * per, (world.rank + 1) * per)
        self.text_ids = tokenize(self.loader.dataset.instructions)  # (tasks, L): row t for a trajectory of task t
        refuse_instructions_tokenised_alike(self.loader.dataset.instructions, self.text_ids, spec)
        self.device = world.device
        self.global_batch_size = spec.train.trajectories_per_batch * spec.data.samples_per_traj

    def next_batch(self) -> TrainBatch:
        batch = self.loader.next_batch(self.part)
        b, k = batch["indices"].shape
        text_ids = self.text_ids[torch.from_numpy(batch["tasks"])]  # (b, L)
        obs = Observation(torch.from_numpy(batch["images"]), torch.from_numpy(batch["proprio"]),
                          text_ids[:, None].expand(b, k, -1).contiguous())
        grasp, counted = (torch.from_numpy(batch[key]).to(self.device) if key in batch else None
                          for key in ("grasp", "grasp_counted"))
        return TrainBatch(obs.to(self.device), torch.from_numpy(batch["actions"]).to(self.device), grasp, counted)

    def state_dict(self) -> dict:
        return self.loader.state_dict()

    def load_state_dict(self, state: dict) -> None:
        self.loader.load_state_dict(state)


def refuse_instructions_tokenised_alike(instructions: list[str], text_ids: torch.Tensor, spec: Spec) -> None:
    """Tasks whose instructions truncate to the same tokens could only be told apart by the scene."""
    alike = tokenised_alike(instructions, text_ids)
    if alike:
        a, b = alike[0]
        raise SpecError(f"the instructions {a!r} and {b!r} are the same after tokenising to "
                        f"model.llm.max_text_tokens={spec.model.llm.max_text_tokens} tokens: the policy could not tell "
                        "their tasks apart; give it more tokens", "model.llm.max_text_tokens")
