"""A walk sweep's stability map (issue 29, section 3's gain map): the grid from a table's rows
by its definition, the figure a sweep draws from it, and the refusals."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.figures.sweep import default_figures
from swingleg_pin.walking.maps import stability_map


def _rows() -> list[dict]:
    """A 3 (alpha) x 2 (beta) consensus map: stable, unstable, fell, no gait, and one failed
    cell of a second beta left out."""
    cells = [  # alpha, beta, outcome, max |lambda|, max Re eig H
        (0.05, 100.0, "walking", 0.92, -0.95), (0.1, 100.0, "walking", 1.44, -2.0),
        (0.3, 100.0, "fell", 0.7, -5.0), (0.05, 300.0, "no_gait", None, -1.2),
        (0.1, 300.0, "walking", 0.69, -5.73), (0.3, 300.0, "walking", 0.8, -10.5),
    ]  # fmt: skip
    rows = [{"alpha": a, "beta": b, "status": "ok", "outcome": o, "max_abs_multiplier": m,
             "consensus_max_real_eigenvalue": c} for a, b, o, m, c in cells]  # fmt: skip
    rows.append({"alpha": 0.1, "beta": 900.0, "status": "failed", "outcome": None})
    return rows


def test_the_map_of_a_table_by_its_definition() -> None:
    m = stability_map(_rows(), "alpha", "beta")
    np.testing.assert_array_equal(m.xs, [0.05, 0.1, 0.3])
    np.testing.assert_array_equal(m.ys, [100.0, 300.0])  # the failed cell's beta left out
    assert m.multiplier[0, 1] == 1.44 and np.isnan(m.multiplier[1, 0])
    assert m.outcome[0, 2] == "fell" and m.outcome[1, 0] == "no_gait"
    np.testing.assert_array_equal(m.stable, [[True, False, False], [False, True, True]])
    assert m.consensus_stable.all()  # the condition holds everywhere, the gait does not
    assert m.agreement() == pytest.approx(3 / 6)
    without = [{**r, "consensus_max_real_eigenvalue": None} for r in _rows()]
    assert stability_map(without, "alpha", "beta").agreement() is None


def test_a_two_axis_walk_sweep_draws_its_map(tmp_path) -> None:
    df = pd.DataFrame(_rows())
    df.attrs["axes"] = ["alpha", "beta"]
    files = default_figures(df, "walk", tmp_path)
    assert [f.name for f in files] == ["walk_stability_map.png"]
    assert files[0].stat().st_size > 10_000
    df.attrs["axes"] = ["alpha"]  # one varied axis: no map
    assert default_figures(df[df["beta"] == 100.0], "walk", tmp_path / "one") == []


def test_the_map_refuses_two_cells_at_one_point() -> None:
    rows = _rows() + [{**_rows()[0], "steps": 5}]
    with pytest.raises(InvalidParameterError, match="two cells at alpha = 0.05"):
        stability_map(rows, "alpha", "beta")
    with pytest.raises(InvalidParameterError, match="'gamma' is not in the walk table"):
        stability_map(_rows(), "alpha", "gamma")
