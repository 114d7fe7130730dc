"""Collection: scripted-expert demos into the robomimic/LIBERO HDF5 layout, and the demo file of a spec.

    path = ensure_dataset(spec)       # dataset_path(spec), collected first when missing, then checked
    python -m unifs.collect EXPERIMENT [overrides...]

The simulator (unifs.envs) is imported only when a collection runs (unifs.collect.collector), so
finding and checking a spec's demo file stays light.
"""
from .ensure import check_dataset, ensure_dataset
from .settings import check_collect_settings, collect_settings, dataset_path, fingerprint

__all__ = ["check_collect_settings", "check_dataset", "collect_settings", "dataset_path", "ensure_dataset", "fingerprint"]
