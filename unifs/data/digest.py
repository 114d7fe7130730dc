"""A demo file's content digest: sha256 over every group's and dataset's name, attributes and values,
so that two files hold the same demos exactly when their digests are equal, however HDF5 laid out the
bytes (compression, chunking, the order they were written in). A training records the digest of each
file it reads (trained.json, and the checkpoint, which refuses to resume on other demos)."""
from __future__ import annotations

import hashlib
from pathlib import Path

import h5py
import numpy as np

from .layout import open_demo_file


def content_digest(path: str | Path) -> str:
    h = hashlib.sha256()
    with open_demo_file(path) as f:
        add_attrs(h, f)
        f.visititems(lambda name, obj: add_object(h, name, obj))  # visits in name order
    return h.hexdigest()[:16]


def add_object(h, name: str, obj) -> None:
    h.update(name.encode() + b"\0")
    add_attrs(h, obj)
    if isinstance(obj, h5py.Dataset):
        add_value(h, obj[()])


def add_attrs(h, obj) -> None:
    for key in sorted(obj.attrs):
        h.update(key.encode() + b"=")
        add_value(h, obj.attrs[key])


def add_value(h, value) -> None:
    value = np.asarray(value)
    h.update(f"{value.dtype.str}{value.shape}".encode())
    if value.dtype.kind == "O":  # variable-length strings: their text, not the pointers
        h.update(repr(value.tolist()).encode())
    else:
        h.update(np.ascontiguousarray(value).tobytes())


def main(argv: list[str] | None = None) -> int:
    """python -m unifs.data.digest FILE...: each demo file's content digest, as trained.json records it."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m unifs.data.digest", description=main.__doc__)
    parser.add_argument("files", nargs="+", help="demo HDF5 files")
    for path in parser.parse_args(argv).files:
        print(f"{content_digest(path)}  {path}")
    return 0


if __name__ == "__main__":
    from unifs.cli import run_main

    run_main(main)
