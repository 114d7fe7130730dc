"""The policy an evaluation runs: a run's checkpoint (or snapshot) weights with the action normaliser
of its training demos, or randomly initialised weights (`eval.untrained`, a wiring check)."""
from __future__ import annotations

from pathlib import Path

import torch

from unifs.config import Spec
from unifs.run_dirs import NORMALIZATION, evaluation_weights


def load_trained(spec: Spec, run_dir: Path, device: torch.device):
    """The policy with its checkpoint weights, and the action normaliser of its training data."""
    from unifs.data import ActionNormalizer
    from unifs.model import build_policy

    if spec.eval.untrained:
        return untrained_policy(spec, device)
    weights = evaluation_weights(run_dir, spec.eval.weights, device)
    policy = build_policy(spec).to(device)
    policy.load_state_dict(weights["model"])
    policy.eval()
    return policy, ActionNormalizer.load(run_dir / NORMALIZATION)


def untrained_policy(spec: Spec, device: torch.device):
    """The policy with random weights from train.seed (pretrained_dir towers still load), and an
    identity action normaliser: there are no training data to take statistics from."""
    from unifs.data import ActionNormalizer
    from unifs.model import build_policy

    torch.manual_seed(spec.train.seed)
    policy = build_policy(spec).to(device)
    policy.eval()
    return policy, ActionNormalizer.identity(spec.model.action_dim)


def weights_info(spec: Spec, run_dir: Path) -> dict:
    """What eval.json says about the weights it evaluated."""
    if spec.eval.untrained:
        return {"file": None, "step": 0, "train_seconds": 0.0, "ema": False, "untrained": True,
                "seed": spec.train.seed, "normalizer": "identity"}
    weights = evaluation_weights(run_dir, spec.eval.weights, "cpu", mmap=True)  # the tensors stay on disk
    return {k: weights[k] for k in ("file", "step", "train_seconds", "ema")}
