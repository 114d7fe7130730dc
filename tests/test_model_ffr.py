"""FFR (paper Algorithm 2) on random tensors."""
from __future__ import annotations

import pytest
import torch

from unifs.model import ffr, ffr_index


def algorithm2(h: torch.Tensor, timescales: list[int]) -> torch.Tensor:
    """The paper's loops, literally: H (T, F, N, C), one timescale per F."""
    out = torch.empty_like(h)
    for i, f in enumerate(timescales):
        for t in range(h.shape[0]):
            k = t // f * f
            out[t, i] = h[k, i]
    return out


@pytest.mark.parametrize("length", [16, 13, 7, 1, 5])
def test_ffr_equals_algorithm2(length):
    timescales = [1, 2, 4, 8, 16, 3]
    h = torch.randn(length, len(timescales), 5, 3)
    expected = algorithm2(h, timescales)
    got = torch.stack([ffr(h[:, i], f, dim=0) for i, f in enumerate(timescales)], dim=1)
    assert torch.equal(got, expected)


def test_ffr_along_temporal_dim_of_a_batch():
    h = torch.randn(3, 10, 4)  # (B, K', C)
    out = ffr(h, 4, dim=1)
    assert torch.equal(out[:, 0:4], h[:, [0, 0, 0, 0]])
    assert torch.equal(out[:, 8:10], h[:, [8, 8]])
    assert ffr_index(10, 4).tolist() == [0, 0, 0, 0, 4, 4, 4, 4, 8, 8]


def test_interval_one_is_identity():
    h = torch.randn(6, 2)
    assert ffr(h, 1, dim=0) is h


def test_gradients_reach_block_starts_only():
    h = torch.randn(11, 3, requires_grad=True)
    ffr(h, 4, dim=0).sum().backward()
    # block starts 0, 4, 8 receive the gradient of every copy; the other positions none
    expected = torch.zeros(11)
    expected[[0, 4, 8]] = torch.tensor([4.0, 4.0, 3.0])
    assert torch.equal(h.grad[:, 0], expected)


def test_bad_interval_is_refused():
    with pytest.raises(ValueError):
        ffr_index(4, 0)
    with pytest.raises(ValueError):
        ffr_index(4, 2, phase=-1)


def test_a_phase_starts_the_batch_inside_a_block():
    """Phase 3 at interval 4: the blocks of a window that began 3 steps after a refresh, the first
    one cut to its last position (computed fresh), then every 4th position."""
    assert ffr_index(10, 4, phase=3).tolist() == [0, 1, 1, 1, 1, 5, 5, 5, 5, 9]
    assert ffr_index(10, 4, phase=4).tolist() == ffr_index(10, 4).tolist()  # a whole block: no phase
    h = torch.randn(10, 2, requires_grad=True)
    ffr(h, 4, dim=0, phase=3).sum().backward()
    assert h.grad[:, 0].tolist() == [1, 4, 0, 0, 0, 4, 0, 0, 0, 1]


@pytest.mark.parametrize("phase", [1, 5, 15])
def test_one_phase_keeps_the_groups_nested(phase):
    """Every block start of a slower group is a block start of each faster one."""
    starts = [set(ffr_index(40, n, phase=phase).tolist()) for n in (1, 2, 4, 8, 16)]
    assert all(slow <= fast for fast, slow in zip(starts, starts[1:]))
