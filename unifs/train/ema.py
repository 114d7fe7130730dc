"""Exponential moving average of the weights: what evaluation runs when train.ema_decay > 0.

Floating-point entries of the state dict move towards the live weights by (1 - d) each step,
d = min(decay, (1 + step) / (10 + step)) so the first steps are not dominated by the random init;
other entries (integer buffers) are copied.
"""
from __future__ import annotations

import torch
from torch import nn


class WeightAverage:
    def __init__(self, model: nn.Module, decay: float):
        self.decay = decay
        self.weights = {k: v.detach().clone() for k, v in model.state_dict().items()}

    @torch.no_grad()
    def update(self, model: nn.Module, step: int) -> None:
        d = min(self.decay, (1 + step) / (10 + step))
        for key, value in model.state_dict().items():
            if value.dtype.is_floating_point:
                self.weights[key].lerp_(value, 1.0 - d)
            else:
                self.weights[key].copy_(value)

    def state_dict(self) -> dict[str, torch.Tensor]:
        return self.weights

    def load_state_dict(self, weights: dict[str, torch.Tensor]) -> None:
        for key, value in weights.items():
            self.weights[key].copy_(value)
