"""Demonstrations: the HDF5 layout, a lazy dataset, action normalisation, temporal batches.

    loader = build_loader(spec, path)      # loader.next_batch() -> dict (see loader.py)
    loader = build_loader(spec, [path, ...])   # several files (a suite): one task, one instruction each
    python -m unifs.data.digest FILE...        # a file's content digest, as trained.json records it

Reads demo files only: never imports unifs.model, unifs.envs or unifs.collect (which finds a
spec's demo file and collects it with the simulator when missing: unifs.collect.ensure_dataset).
"""
from .build import build_loader, load_normalizer
from .dataset import DemoDataset
from .files import DemoFiles
from .grasp import GraspTargets, grasp_point
from .layout import obs_key
from .loader import TemporalBatchLoader, to_torch
from .normalize import ActionNormalizer
from .sampler import TemporalBatchSampler, temporal_indices

__all__ = [
    "ActionNormalizer", "DemoDataset", "DemoFiles", "GraspTargets", "TemporalBatchLoader", "TemporalBatchSampler", "build_loader",
    "grasp_point", "load_normalizer", "obs_key", "temporal_indices", "to_torch",
]
