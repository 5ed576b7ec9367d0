"""Communication graphs of leader-follower consensus (seed 001, section 2.1).

``n`` follower agents (the leg's coordinates) plus one virtual leader, node
index ``n``. For an undirected graph: adjacency ``A`` (eq. 1), degree ``D``
(eq. 2), Laplacian ``L = D - A`` (eq. 3), and the grounded Laplacian ``F``: ``L``
without the leader's row and column (eq. 9), scaled by ``beta`` (eq. 37).
``-F`` is Hurwitz exactly when every agent can reach the leader.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from swingleg_pin.errors import GraphError, InputFileError, ResourceLimitError
from swingleg_pin.limits import MAX_GRAPH_BYTES
from swingleg_pin.validation import read_text_file


@dataclass(frozen=True)
class Graph:
    """An undirected graph over ``n`` followers and a leader (node ``n``).

    Attributes:
        n: number of followers.
        edges: pairs of node indices, 0..n (n = leader), without self-loops.
        names: follower names (for messages), length n.
        weights: positive weight of each edge (the adjacency entry ``a_ij``),
            one per edge; empty = every edge weighs 1 (seed 001's graphs).
    """

    n: int
    edges: tuple[tuple[int, int], ...]
    names: tuple[str, ...] = ()
    weights: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.n < 1:
            raise GraphError(f"a graph needs at least one follower, got {self.n}")
        names = self.names or tuple(f"agent {i}" for i in range(self.n))
        if len(names) != self.n:
            raise GraphError(f"{len(names)} names for {self.n} followers")
        object.__setattr__(self, "names", tuple(names))
        weights = self.weights or (1.0,) * len(self.edges)
        if len(weights) != len(self.edges):
            raise GraphError(f"{len(weights)} weights for {len(self.edges)} edges")
        clean: dict[tuple[int, int], float] = {}
        for e, w in zip(self.edges, weights, strict=True):
            if len(e) != 2:
                raise GraphError(f"an edge joins two nodes, got {e!r}")
            i, j = int(e[0]), int(e[1])
            for k in (i, j):
                if not 0 <= k <= self.n:
                    raise GraphError(f"edge {e!r}: node {k} is not 0..{self.n} ({self.n} = leader)")
            if i == j:
                raise GraphError(f"edge {e!r} is a self-loop")
            if isinstance(w, bool) or not isinstance(w, int | float) or not 0 < w < math.inf:
                raise GraphError(f"edge {e!r}: weight must be a finite number > 0, got {w!r}")
            key = (min(i, j), max(i, j))
            if clean.setdefault(key, float(w)) != float(w):
                raise GraphError(f"edge {e!r} is given twice with different weights")
        object.__setattr__(self, "edges", tuple(sorted(clean)))
        object.__setattr__(self, "weights", tuple(clean[e] for e in self.edges))
        unreachable = self.unreachable()
        if unreachable:
            who = ", ".join(repr(self.names[i]) for i in unreachable)
            raise GraphError(f"agents {who} cannot reach the leader: -F would not be Hurwitz")

    def _label(self, k: int) -> str:
        return "leader" if k == self.n else self.names[k]

    def unreachable(self) -> list[int]:
        """Followers with no path to the leader."""
        neighbours: dict[int, set[int]] = {k: set() for k in range(self.n + 1)}
        for i, j in self.edges:
            neighbours[i].add(j)
            neighbours[j].add(i)
        seen, stack = {self.n}, [self.n]
        while stack:
            for m in neighbours[stack.pop()] - seen:
                seen.add(m)
                stack.append(m)
        return [k for k in range(self.n) if k not in seen]

    @property
    def adjacency(self) -> np.ndarray:
        """``A``, (n+1, n+1), leader last."""
        a = np.zeros((self.n + 1, self.n + 1))
        for (i, j), w in zip(self.edges, self.weights, strict=True):
            a[i, j] = a[j, i] = w
        return a

    @property
    def degree(self) -> np.ndarray:
        """``D``, (n+1, n+1)."""
        return np.diag(self.adjacency.sum(axis=1))

    @property
    def laplacian(self) -> np.ndarray:
        """``L = D - A``, (n+1, n+1)."""
        return self.degree - self.adjacency

    def grounded(self, beta: float = 1.0) -> np.ndarray:
        """``F = beta L[:n, :n]`` (leader's row and column removed), (n, n)."""
        if not (np.isfinite(beta) and beta > 0.0):
            raise GraphError(f"beta must be > 0, got {beta!r}")
        return float(beta) * self.laplacian[: self.n, : self.n]

    # ---------------------------------------------------------- constructors
    @classmethod
    def path(cls, n: int, names: Sequence[str] = ()) -> Graph:
        """Leader - agent 0 - agent 1 - ... - agent n-1 (seed 001's Fig. 2a for n = 2).

        Example:
            >>> Graph.path(2).grounded(200.0)  # seed 001's eq. (31) times beta
            array([[ 400., -200.],
                   [-200.,  200.]])"""
        edges = [(n, 0)] + [(i, i + 1) for i in range(n - 1)]
        return cls(n, tuple(edges), tuple(names))

    @classmethod
    def complete(cls, n: int, names: Sequence[str] = ()) -> Graph:
        """Every pair of nodes joined, leader included (Fig. 2b for n = 2)."""
        edges = [(i, j) for i in range(n + 1) for j in range(i + 1, n + 1)]
        return cls(n, tuple(edges), tuple(names))

    @classmethod
    def from_file(cls, path: str | Path, names: Sequence[str]) -> Graph:
        """Read a graph file: JSON ``{"edges": [[a, b], ...], "weights": [w, ...]}`` (weights
        optional; an edge may also be ``[a, b, w]``), or text lines ``a b`` or ``a b w``.

        Nodes are follower names (``names``), follower indices, or ``leader``;
        weights are positive numbers (default 1). Unknown JSON keys are refused.
        """
        path = Path(path)
        try:
            text = read_text_file(path, "graph file", MAX_GRAPH_BYTES)
        except ResourceLimitError:
            raise
        except InputFileError as exc:
            raise GraphError(str(exc)) from None
        weights: list[object] | None = None
        if path.suffix.lower() == ".json":
            try:
                doc = json.loads(text)
            except ValueError as exc:
                raise GraphError(f"{path}: not JSON ({exc})") from None
            if not isinstance(doc, dict) or "edges" not in doc:
                raise GraphError(f"{path}: not a graph file; expected an object with 'edges'")
            unknown = sorted(set(doc) - {"edges", "weights"})
            if unknown:
                raise GraphError(f"{path}: unknown key(s) {unknown}; a graph has edges, weights")
            raw, weights = doc["edges"], doc.get("weights")
            if not isinstance(raw, list) or not all(isinstance(e, list) for e in raw):
                raise GraphError(f"{path}: 'edges' must be a list of [a, b] pairs")
            if weights is not None and not (isinstance(weights, list) and len(weights) == len(raw)):
                raise GraphError(f"{path}: 'weights' must be a list of {len(raw)} numbers")
        else:
            raw = [ln.split() for ln in text.splitlines() if ln.strip() and not ln.startswith("#")]
        n = len(names)
        lookup = {name: i for i, name in enumerate(names)} | {"leader": n}

        def node(x: object) -> int:
            key = str(x)
            if key in lookup:
                return lookup[key]
            try:
                return int(key)
            except ValueError:
                raise GraphError(
                    f"{path}: unknown node {key!r} (agents: {', '.join(names)}, or 'leader')"
                ) from None

        def weight(x: object) -> object:
            if isinstance(x, str):
                try:
                    return float(x)
                except ValueError:
                    raise GraphError(f"{path}: edge weight {x!r} is not a number") from None
            return x

        edges, ws = [], []
        for k, e in enumerate(raw):
            if len(e) not in (2, 3) or (len(e) == 3 and weights is not None):
                raise GraphError(f"{path}: edge {k + 1} must be two nodes (and a weight): {e!r}")
            edges.append((node(e[0]), node(e[1])))
            ws.append(weight(e[2]) if len(e) == 3 else weights[k] if weights else 1.0)
        try:
            # the weights are checked by the graph itself (finite, > 0)
            return cls(n, tuple(edges), tuple(names), tuple(cast(list[float], ws)))
        except GraphError as exc:
            raise GraphError(f"{path}: {exc}") from None


def make_graph(kind: str, names: Sequence[str]) -> Graph:
    """``"path"``, ``"complete"`` or a graph file, over the agents ``names``."""
    n = len(names)
    if kind == "path":
        return Graph.path(n, names)
    if kind == "complete":
        return Graph.complete(n, names)
    if Path(kind).exists():
        return Graph.from_file(kind, names)
    raise GraphError(f"unknown graph {kind!r}: 'path', 'complete' or an existing file")
