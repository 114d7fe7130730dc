"""Random-shift augmentation of training images (DrQ / robomimic's crop randomiser).

Each image is padded by `pad` pixels (edge pixels repeated) and cropped back to its size at a random
offset. One offset per trajectory and camera of a temporal batch, the same for its K' samples: the
features that FFR carries from an earlier sample then come from an image shifted like the current
one, as at inference, where nothing is shifted.
"""
from __future__ import annotations

import numpy as np


def random_shift(images: np.ndarray, rng: np.random.Generator, pad: int) -> np.ndarray:
    """uint8 (B, K', n_cams, H, W, 3) -> the same shape, each (trajectory, camera) shifted by up to ±pad."""
    if pad == 0:
        return images
    b, _, cams, h, w, _ = images.shape
    padded = edge_pad(images, pad)
    offsets = rng.integers(0, 2 * pad + 1, size=(b, cams, 2))
    out = np.empty_like(images)
    for i in range(b):
        for c in range(cams):
            dy, dx = offsets[i, c]
            out[i, :, c] = padded[i, :, c, dy : dy + h, dx : dx + w]
    return out


def edge_pad(images: np.ndarray, pad: int) -> np.ndarray:
    """np.pad(mode="edge") on the H and W axes of (..., H, W, 3), by slice copies (np.pad is ~10x slower)."""
    h, w = images.shape[-3:-1]
    out = np.empty(images.shape[:-3] + (h + 2 * pad, w + 2 * pad, images.shape[-1]), images.dtype)
    out[..., pad : pad + h, pad : pad + w, :] = images
    out[..., :pad, pad : pad + w, :] = images[..., :1, :, :]
    out[..., pad + h :, pad : pad + w, :] = images[..., -1:, :, :]
    out[..., :, :pad, :] = out[..., :, pad : pad + 1, :]
    out[..., :, pad + w :, :] = out[..., :, pad + w - 1 : pad + w, :]
    return out
