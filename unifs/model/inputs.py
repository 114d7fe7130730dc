"""What the policy reads: camera images, proprioception and the tokenised instruction."""
from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Observation:
    """One or many observations; every field shares the same leading dims (e.g. (B, K') in training).

    images:   uint8 (..., n_cams, H, W, 3), cameras in order agentview, eye_in_hand; any H, W
    proprio:  float (..., proprio_dim), eef position, eef axis-angle, gripper qpos (normalised)
    text_ids: long  (..., L) from `policy.tokenize`
    """

    images: torch.Tensor
    proprio: torch.Tensor
    text_ids: torch.Tensor

    @property
    def leading_shape(self) -> tuple[int, ...]:
        return tuple(self.proprio.shape[:-1])

    def check(self) -> None:
        lead = self.leading_shape
        if self.images.dtype != torch.uint8 or self.images.dim() != len(lead) + 4 or self.images.shape[-1] != 3:
            raise ValueError(f"images must be uint8 (..., n_cams, H, W, 3), got {self.images.dtype} {tuple(self.images.shape)}")
        if tuple(self.images.shape[: len(lead)]) != lead or tuple(self.text_ids.shape[: len(lead)]) != lead:
            raise ValueError(
                f"leading dims differ: images {tuple(self.images.shape)}, proprio {tuple(self.proprio.shape)}, "
                f"text_ids {tuple(self.text_ids.shape)}"
            )
        if self.text_ids.dim() != len(lead) + 1:
            raise ValueError(f"text_ids must be (..., L), got {tuple(self.text_ids.shape)}")

    def flat(self) -> dict[str, torch.Tensor]:
        """The fields with all leading dims merged into one: the policy's per-sample state."""
        self.check()
        n = len(self.leading_shape)
        return {
            "images": self.images.flatten(0, n - 1) if n else self.images[None],
            "proprio": self.proprio.float().flatten(0, n - 1) if n else self.proprio.float()[None],
            "text_ids": self.text_ids.long().flatten(0, n - 1) if n else self.text_ids.long()[None],
        }

    def to(self, device: torch.device | str) -> "Observation":
        return Observation(self.images.to(device), self.proprio.to(device), self.text_ids.to(device))

    def __getitem__(self, index) -> "Observation":
        """Index the leading dims, e.g. obs[0, t] is the single observation at position t."""
        return Observation(self.images[index], self.proprio[index], self.text_ids[index])
