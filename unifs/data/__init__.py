"""Demonstrations: the HDF5 layout, a lazy dataset, action normalisation, temporal batches.

    path = ensure_dataset(spec)            # collects with the scripted expert when missing
    loader = build_loader(spec, path)      # loader.next_batch() -> dict (see loader.py)

Never imports unifs.model, and imports the simulator only to collect.
"""
from .dataset import DemoDataset
from .ensure import build_loader, check_matches, dataset_path, ensure_dataset, load_normalizer
from .layout import obs_key
from .loader import TemporalBatchLoader, to_torch
from .normalize import ActionNormalizer
from .sampler import TemporalBatchSampler, temporal_indices

__all__ = [
    "ActionNormalizer", "DemoDataset", "TemporalBatchLoader", "TemporalBatchSampler", "build_loader",
    "check_matches", "dataset_path", "ensure_dataset", "load_normalizer", "obs_key", "temporal_indices", "to_torch",
]
