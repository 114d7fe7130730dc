"""`<out>.partial/`: the attempts of an unfinished collection, kept so that a rerun resumes it."""
from __future__ import annotations

import json
from pathlib import Path

from unifs.atomic import atomic_write_json
from unifs.errors import SpecError


class Partial:
    """`<out>.partial/`: collect.json (the fingerprint) and one result file per finished attempt."""

    def __init__(self, out: Path, fp: dict):
        self.dir = out.with_name(out.name + ".partial")
        self.dir.mkdir(parents=True, exist_ok=True)
        meta = self.dir / "collect.json"
        if meta.is_file():
            old = json.loads(meta.read_text())
            if old != fp:
                diff = [k for k in fp if old.get(k) != fp[k]]
                raise SpecError(f"{self.dir}: an unfinished collection with other settings ({', '.join(diff)}) is "
                                "there; rerun with the same settings to resume it, or delete the folder")
        else:
            atomic_write_json(meta, fp)

    def demo_file(self, i: int) -> Path:
        return self.dir / f"attempt_{i:06d}.h5"

    def fail_file(self, i: int) -> Path:
        return self.dir / f"attempt_{i:06d}.failed"

    def known(self) -> dict[int, bool]:
        """Attempt index -> success, for every attempt already finished."""
        out = {int(p.stem.split("_")[1]): True for p in self.dir.glob("attempt_*.h5")}
        out.update({int(p.stem.split("_")[1]): False for p in self.dir.glob("attempt_*.failed")})
        return out


def resumed_prefix(known: dict[int, bool]) -> int:
    """How many attempts 0, 1, ... are finished already."""
    n = 0
    while n in known:
        n += 1
    return n
