"""Collection: scripted-expert demos into the robomimic/LIBERO HDF5 layout, and the demo files of a spec.

    paths = ensure_datasets(spec)     # dataset_paths(spec): one file, data.paths, or a suite's folder;
                                      # collected first when missing, then checked
    python -m unifs.collect EXPERIMENT [overrides...]   # a suite: one file per task

The simulator (robosuite) is imported only when a collection runs (unifs.collect.collector), so
finding and checking a spec's demo files stays light (the task registry needs no simulator).
"""
from .ensure import check_dataset, ensure_dataset, ensure_datasets
from .settings import (DemoFile, check_collect_settings, collect_settings, dataset_path, dataset_paths, demo_files,
                       fingerprint)

__all__ = ["DemoFile", "check_collect_settings", "check_dataset", "collect_settings", "dataset_path", "dataset_paths",
           "demo_files", "ensure_dataset", "ensure_datasets", "fingerprint"]
