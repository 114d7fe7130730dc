"""Mean and standard error over training seeds, for the tables and curves made from results.csv."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence


@dataclass(frozen=True)
class Estimate:
    """Mean of per-seed values, and the standard error of that mean (None for a single value)."""
    values: tuple[float, ...]

    @property
    def n(self) -> int:
        return len(self.values)

    @property
    def mean(self) -> float:
        return math.fsum(self.values) / self.n

    @property
    def se(self) -> float | None:
        if self.n < 2:
            return None
        var = math.fsum((v - self.mean) ** 2 for v in self.values) / (self.n - 1)
        return math.sqrt(var / self.n)


def estimate(values: Sequence[float]) -> Estimate | None:
    finite = tuple(float(v) for v in values if not math.isnan(float(v)))
    return Estimate(finite) if finite else None


def seed_key(seed: str) -> tuple[int, object]:
    """Numeric seeds in numeric order, others after them in text order."""
    return (0, int(seed)) if seed.lstrip("-").isdigit() else (1, seed)


def first_seen(items: Sequence[str]) -> list[str]:
    return list(dict.fromkeys(items))
