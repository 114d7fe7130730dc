"""Group and latent tables from the spec: paper layout (docs/method.md §2), LVI, MLS, nesting."""
from __future__ import annotations

from pathlib import Path

import pytest

from unifs.config import load_spec
from unifs.errors import SpecError
from unifs.model import Schedule
from unifs.model.schedule import due_groups

ROOT = Path(__file__).resolve().parents[1]


def paper_cfg():
    return load_spec(ROOT / "experiments/unifs.yaml", ["model=paper"]).model


def ranges(groups: list[int]) -> list[tuple[int, int, int]]:
    """[(first layer, last layer, group)] of each run."""
    out = []
    for i, g in enumerate(groups):
        if out and out[-1][2] == g:
            out[-1] = (out[-1][0], i, g)
        else:
            out.append((i, i, g))
    return out


def test_paper_group_table_is_spec_section_2():
    cfg = paper_cfg()
    s = Schedule(cfg, lvi=True)
    intervals = load_spec(ROOT / "experiments/unifs.yaml", ["model=paper"]).schedule.intervals
    assert intervals == [1, 2, 4, 8, 16]
    as_intervals = lambda groups: [(a, b, intervals[g]) for a, b, g in ranges(groups)]
    assert as_intervals(s.tower_groups["dinov2"]) == [(0, 11, 1), (12, 17, 2), (18, 23, 4)]
    assert as_intervals(s.tower_groups["siglip"]) == [(0, 11, 1), (12, 17, 2), (18, 26, 4)]
    assert as_intervals(s.llm_groups) == [(0, 2, 4), (3, 11, 8), (12, 23, 16)]
    assert (cfg.dinov2.hidden_size, cfg.siglip.hidden_size, cfg.llm.hidden_size) == (1024, 1152, 896)
    assert (cfg.llm.num_heads, cfg.llm.num_kv_heads, cfg.llm.intermediate_size) == (14, 2, 4864)
    assert cfg.image_size // cfg.dinov2.patch_size == 16 and cfg.num_action_queries == 64


def test_paper_latent_table_is_spec_section_2():
    s = Schedule(paper_cfg(), lvi=False)
    intervals = [1, 2, 4, 8, 16]
    table = {}
    for lat in s.latents:
        table.setdefault(intervals[lat.group], []).append(lat.name)
    assert table == {
        1: [f"vision.{i}" for i in range(7, 12)],
        2: [f"vision.{i}" for i in range(13, 18)],
        4: ["llm.0", "llm.1", "llm.2"],
        8: [f"llm.{i}" for i in range(8, 12)],
        16: [f"llm.{i}" for i in (12, 13, 14, 15, 21, 22, 23)],
    }
    assert len(s.latents) == 24


def test_lvi_reverses_the_mapping_and_caches_the_first_blocks():
    cfg = paper_cfg()
    plain, inverted = Schedule(cfg, lvi=False), Schedule(cfg, lvi=True)
    assert [l.name for l in inverted.expert_latents] == [l.name for l in plain.expert_latents][::-1]
    assert inverted.expert_latents[0].name == "llm.23" and inverted.expert_latents[-1].name == "vision.7"
    # without LVI block 0 reads a fast latent: the whole expert runs every step (group 0)
    assert plain.expert_groups == [0] * 24
    # with LVI: 7 blocks at 16, 4 at 8, 3 at 4, 5 at 2, 5 at 1
    assert ranges(inverted.expert_groups) == [(0, 6, 4), (7, 10, 3), (11, 13, 2), (14, 18, 1), (19, 23, 0)]


def test_mls_groups_are_the_k_frequency_runs():
    cfg = paper_cfg()
    assert Schedule(cfg, lvi=True).mls_ends == [6, 10, 13, 18, 23]
    assert Schedule(cfg, lvi=False).mls_ends == [4, 9, 12, 16, 23]


@pytest.mark.parametrize("bad", [[1, 2, 3, 8, 16], [1, 2, 4, 8], [0, 1, 2, 4, 8], [2, 1, 4, 8, 16]])
def test_non_nested_schedule_is_refused(bad):
    with pytest.raises(SpecError):
        Schedule(paper_cfg(), lvi=True).check(bad)


def test_due_groups():
    iv = [1, 2, 4, 8, 16]
    assert due_groups(iv, 0) == [0, 1, 2, 3, 4]
    assert due_groups(iv, 1) == [0]
    assert due_groups(iv, 6) == [0, 1]
    assert due_groups(iv, 24) == [0, 1, 2, 3]
