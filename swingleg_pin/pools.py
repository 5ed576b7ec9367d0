"""Pinocchio's batched algorithms over many members' models.

:class:`ModelPools` groups the members of a batch by model (equal models share
one ``pinocchio.ModelPool``) and runs ``abaInParallel`` / ``rneaInParallel``
on a subset of the members, column by column: each member's result is the
algorithm on its own state alone, whatever else shares the call.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from swingleg_pin.errors import InvalidParameterError


class ModelPools:
    """One ``ModelPool`` per distinct model of a batch.

    Args:
        models: ``models[j]`` is member ``j``'s Pinocchio model (all of one nv).
        threads: OpenMP threads of each batched call (>= 1).
    """

    def __init__(self, models: Sequence[pin.Model], threads: int = 1) -> None:
        if not models:
            raise InvalidParameterError("a batch needs at least one member")
        if int(threads) != threads or threads < 1:
            raise InvalidParameterError(f"threads must be an integer >= 1, got {threads!r}")
        self.threads = int(threads)
        self.nv = models[0].nv
        distinct: list[pin.Model] = []
        group = np.empty(len(models), dtype=np.intp)
        for j, model in enumerate(models):
            if model.nv != self.nv or model.nq != self.nv:
                raise InvalidParameterError(
                    f"batch member {j}: model {model.name!r} has nq = {model.nq}, nv = "
                    f"{model.nv}; the batch's first member has nv = {self.nv} (one structure)"
                )
            for g, known in enumerate(distinct):
                if model is known or model == known:
                    group[j] = g
                    break
            else:
                group[j] = len(distinct)
                distinct.append(model)
        self.group = group
        self.pools = [pin.ModelPool(m, self.threads) for m in distinct]

    def _apply(
        self,
        algorithm: Callable[..., np.ndarray],
        members: np.ndarray,
        q: np.ndarray,
        v: np.ndarray,
        x: np.ndarray,
    ) -> np.ndarray:
        nv = self.nv
        if len(self.pools) == 1:
            out = algorithm(self.threads, self.pools[0], q.T, v.T, x.T)
            return out.reshape(nv, -1).T  # one member comes back as a vector
        out = np.empty_like(x)
        groups = self.group[members]
        for g, pool in enumerate(self.pools):
            rows = np.flatnonzero(groups == g)
            if rows.size:
                part = algorithm(self.threads, pool, q[rows].T, v[rows].T, x[rows].T)
                out[rows] = part.reshape(nv, -1).T
        return out

    def aba(self, members: np.ndarray, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Accelerations of the rows (members ``members``), each (m, nv)."""
        return self._apply(pin.abaInParallel, members, q, v, tau)

    def rnea(self, members: np.ndarray, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics of the rows, (m, nv)."""
        return self._apply(pin.rneaInParallel, members, q, v, a)
