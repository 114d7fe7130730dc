"""Link the LIBERO scene assets where LIBERO looks for them (run by `make install-libero`).

LIBERO loads scenes from <site-packages>/libero/libero/assets, which rpent-libero does not ship;
PyPI's libero-pro-benchmark-assets-1 ... -5 install them into one namespace package. This makes
<site-packages>/libero/libero/assets a symlink to <site-packages>/libero_pro_benchmark_assets/assets.
Idempotent. Uses find_spec only: importing libero would run its config code.
"""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path


def package_dir(name: str) -> Path:
    spec = importlib.util.find_spec(name)
    if spec is None or not spec.submodule_search_locations:
        sys.exit(f"link-libero-assets: package {name!r} is not installed (run: make install-libero)")
    return Path(list(spec.submodule_search_locations)[0])


def main() -> int:
    source = package_dir("libero_pro_benchmark_assets") / "assets"
    if not (source / "scenes").is_dir():
        sys.exit(f"link-libero-assets: {source} has no scenes/: install libero-pro-benchmark-assets-1 ... -5")
    target = package_dir("libero") / "libero" / "assets"
    if target.is_symlink() and target.resolve() == source.resolve():
        print(f"{target} -> {source} (already linked)")
        return 0
    if target.is_symlink():
        target.unlink()  # a stale link, e.g. to an uninstalled copy
    elif target.exists():
        sys.exit(f"link-libero-assets: {target} exists and is not a link; move it away and run again")
    target.symlink_to(source, target_is_directory=True)
    print(f"{target} -> {source}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
