"""Shared fixtures: random states for the dynamics checks; synthetic gait files."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

N_STATES = 120


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def random_states(rng: np.random.Generator, nv: int, n: int = N_STATES, spread: float = 1.5):
    """``n`` random ``(q, v, a)`` triples, angles within +-spread rad."""
    for _ in range(n):
        yield (
            rng.uniform(-spread, spread, nv),
            rng.uniform(-3.0, 3.0, nv),
            rng.uniform(-10.0, 10.0, nv),
        )


def write_csv(path: Path, columns: dict[str, object]) -> Path:
    """Write a CSV with one column per entry (scalars repeated), full precision; return ``path``."""
    values = list(columns.values())
    n = max(np.size(v) for v in values)
    table = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in values])
    rows = [",".join(f"{x:.17g}" for x in row) for row in table]
    path.write_text(",".join(columns) + "\n" + "\n".join(rows) + "\n")
    return path
