"""Make LIBERO importable without prompts: its config file, and a check that it is installed.

`import libero` reads LIBERO_CONFIG_PATH/config.yaml (keys benchmark_root, bddl_files,
init_states, datasets, assets) and, in some LIBERO packages, asks for the paths with input() when
the file is missing. `prepare_libero()` writes that file first, pointing at the installed package,
so an import never prompts. LIBERO_CONFIG_PATH is left alone when the user set it and it already
holds a config.yaml; otherwise it is set to ~/.cache/unifs/libero/<hash of the package path>, one
folder per installation, so two checkouts (a developer's and CI's clone) never rewrite each other's.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
from pathlib import Path

import yaml

from unifs.atomic import atomic_write_text
from unifs.errors import SpecError

INSTALL_HINT = "install the LIBERO extra with: make install-libero (see docs/tasks.md, LIBERO)"
CONFIG_HOME = Path.home() / ".cache" / "unifs" / "libero"


def libero_root() -> Path:
    """<site-packages>/libero/libero, found without importing libero (its import reads the config)."""
    spec = importlib.util.find_spec("libero")
    if spec is None or not spec.submodule_search_locations:
        raise SpecError(f"LIBERO tasks need the rpent-libero package, which is not installed; {INSTALL_HINT}")
    return Path(list(spec.submodule_search_locations)[0]) / "libero"


def libero_paths(root: Path) -> dict[str, str]:
    """The five config.yaml entries for the package at `root` (LIBERO's own default layout)."""
    return {"benchmark_root": str(root), "bddl_files": str(root / "bddl_files"), "init_states": str(root / "init_files"),
            "datasets": str(root.parent / "datasets"), "assets": str(root / "assets")}


def prepare_libero() -> Path:
    """Write LIBERO_CONFIG_PATH/config.yaml (when unifs owns it or it is missing) and check the
    scene assets are linked; returns the config file. Call before any `import libero`."""
    root = libero_root()
    if not (root / "assets" / "scenes").is_dir():
        raise SpecError(f"{root / 'assets'}: LIBERO's scene assets are missing (not linked); {INSTALL_HINT}")
    user_dir = os.environ.get("LIBERO_CONFIG_PATH")
    if user_dir and (Path(user_dir) / "config.yaml").is_file():
        return Path(user_dir) / "config.yaml"
    config_dir = Path(user_dir) if user_dir else CONFIG_HOME / hashlib.sha256(str(root).encode()).hexdigest()[:12]
    config_dir.mkdir(parents=True, exist_ok=True)
    os.environ["LIBERO_CONFIG_PATH"] = str(config_dir)
    path = config_dir / "config.yaml"
    text = yaml.safe_dump(libero_paths(root), sort_keys=True)
    if not path.is_file() or path.read_text() != text:
        atomic_write_text(path, text)  # worker processes may write it at the same time
    return path
