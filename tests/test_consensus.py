"""Leader-follower consensus: graphs, gains from the derivative layer, the three modes."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from reference import inverted_linearization

import swingleg_pin as sl
from swingleg_pin.cli import main
from swingleg_pin.control.consensus import (
    AgentMap,
    ConsensusController,
    UnderactuatedError,
    consensus_matrices,
    linear_response,
    linearize,
    solve_gains,
)
from swingleg_pin.control.graphs import Graph, GraphError, make_graph
from swingleg_pin.conventions import seed001_inputs_to_joint_torques
from swingleg_pin.errors import InvalidParameterError
from swingleg_pin.experiments.consensus import ConsensusSetup, run_consensus

PI = math.pi


# -------------------------------------------------------------------- graphs
def test_seed001_eq31_matrices():
    path, complete = Graph.path(2), Graph.complete(2)
    np.testing.assert_array_equal(path.laplacian, [[2, -1, -1], [-1, 1, 0], [-1, 0, 1]])
    np.testing.assert_array_equal(path.grounded(), [[2, -1], [-1, 1]])
    np.testing.assert_array_equal(complete.laplacian, [[2, -1, -1], [-1, 2, -1], [-1, -1, 2]])
    np.testing.assert_array_equal(complete.grounded(3.0), 3.0 * np.array([[2, -1], [-1, 2]]))
    np.testing.assert_array_equal(path.degree, np.diag([2, 1, 1]))


@pytest.mark.parametrize("n", [1, 2, 3, 5])
@pytest.mark.parametrize("kind", ["path", "complete"])
def test_laplacian_properties(n, kind):
    g = make_graph(kind, [f"a{i}" for i in range(n)])
    L = g.laplacian
    np.testing.assert_array_equal(L, L.T)
    np.testing.assert_allclose(L.sum(axis=1), 0.0)
    assert np.all(np.linalg.eigvalsh(g.grounded()) > 0)  # -F Hurwitz: all reach the leader


def test_unreachable_agents_are_named():
    with pytest.raises(GraphError, match="'knee', 'ankle' cannot reach the leader"):
        Graph(3, ((3, 0), (1, 2)), ("hip", "knee", "ankle"))


def test_alpha_beta_must_be_positive():
    with pytest.raises(GraphError, match="beta"):
        Graph.path(2).grounded(0.0)
    with pytest.raises(InvalidParameterError, match="alpha"):
        consensus_matrices(np.eye(2), -1.0)
    with pytest.raises(InvalidParameterError, match="alpha"):
        ConsensusSetup(alpha=0.0)
    with pytest.raises(InvalidParameterError, match="beta"):
        ConsensusSetup(beta=-2.0)


def test_graph_files(tmp_path):
    names = ["hip", "knee", "ankle"]
    j = tmp_path / "g.json"
    j.write_text(json.dumps({"edges": [["leader", "hip"], ["hip", "knee"], ["hip", "ankle"]]}))
    g = make_graph(str(j), names)
    assert g.edges == ((0, 1), (0, 2), (0, 3))
    t = tmp_path / "g.txt"
    t.write_text("# star\nleader hip\nleader knee\nleader 2\n")
    assert make_graph(str(t), names).edges == ((0, 3), (1, 3), (2, 3))
    bad = tmp_path / "bad.txt"
    bad.write_text("leader toe\n")
    with pytest.raises(GraphError, match="unknown node 'toe'"):
        make_graph(str(bad), names)
    with pytest.raises(GraphError, match="unknown graph"):
        make_graph("ring", names)


# --------------------------------------------------------------------- gains
def test_gains_at_seed001_default_point_give_h():
    leg = sl.load_leg("inverted")
    agents = AgentMap.absolute(leg)
    np.testing.assert_allclose(agents.positions(np.zeros(2)), [PI, 0.0])
    for graph in (Graph.path(2), Graph.complete(2)):
        F = graph.grounded(200.0)
        lin = linearize(leg, np.zeros(2), np.zeros(2), np.zeros(2), agents)
        K, W = solve_gains(lin.A, lin.B, F, 0.3)
        H, Q = consensus_matrices(F, 0.3)
        np.testing.assert_allclose(lin.A - lin.B @ K, H, atol=1e-9)
        np.testing.assert_allclose(lin.B @ W, Q, atol=1e-9)
        ev = np.sort_complex(np.linalg.eigvals(lin.A - lin.B @ K))
        np.testing.assert_allclose(ev, np.sort_complex(np.linalg.eigvals(H)), atol=1e-7)
        assert np.all(ev.real < 0)


def test_linearization_matches_seed001_appendix_b(rng):
    """The derivative layer in absolute angles against the hand-corrected Appendix B."""
    leg = sl.load_leg("inverted")
    agents = AgentMap.absolute(leg)
    S = leg.absolute_map.matrix
    for _ in range(50):
        theta = np.array([PI + rng.uniform(-0.8, 0.8), rng.uniform(-1, 1)])
        dtheta = rng.uniform(-2, 2, 2)
        u = rng.uniform(-20, 20, 2)  # seed inputs (T1, Tbar2)
        q = leg.from_absolute(theta)
        v = np.linalg.solve(S, dtheta)
        tau = seed001_inputs_to_joint_torques(u, leg.absolute_map)
        lin = linearize(leg, q, v, tau, agents)
        A_ref, B_ref = inverted_linearization(theta, dtheta, u[0], u[1])
        np.testing.assert_allclose(lin.A, A_ref, atol=1e-9)
        np.testing.assert_allclose(lin.B @ S.T, B_ref, atol=1e-12)  # d/du = d/dtau S^T


@pytest.mark.parametrize(
    ("name", "options"),
    [("inverted", {}), ("fixed", {}), ("movable", {}), ("human", {"ankle_joint": True})],
)
def test_fast_gains_equal_the_derivative_layer_solution(name, options, rng):
    leg = sl.load_leg(name, **options)
    n = leg.nv
    F = Graph.complete(n).grounded(50.0)
    for agents in (AgentMap.absolute(leg), AgentMap.joint(leg)):
        ctl = ConsensusController(leg, F, 0.7, lambda t: (np.zeros(n), np.zeros(n)), agents=agents)
        for _ in range(20):
            q = rng.uniform(-0.4, 0.4, n)
            if leg.stop is not None and rng.random() < 0.5:  # stop engaged
                q[leg.stop.index] = leg.stop.stop_position + 0.01 * leg.stop.direction
            v, tau = rng.uniform(-1, 1, n), rng.uniform(-2, 2, n)
            lin = linearize(leg, q, v, tau, agents)
            K1, W1 = solve_gains(lin.A, lin.B, F, 0.7)
            K2, W2 = ctl.gains(q, v, tau)
            scale = np.abs(K1).max()
            np.testing.assert_allclose(K2, K1, atol=1e-9 * scale)
            np.testing.assert_allclose(W2, W1, atol=1e-9 * np.abs(W1).max())
            H, _ = consensus_matrices(F, 0.7)
            np.testing.assert_allclose(lin.A - lin.B @ K1, H, atol=1e-8 * max(1.0, scale))


def test_underactuated_design_is_refused():
    A = np.zeros((4, 4))
    A[:2, 2:] = np.eye(2)
    F = Graph.path(2).grounded()
    with pytest.raises(UnderactuatedError, match="1 inputs cannot place 2 agents"):
        solve_gains(A, np.array([[0.0], [0.0], [1.0], [0.5]]), F, 0.3)
    with pytest.raises(UnderactuatedError, match="singular"):
        solve_gains(A, np.array([[0, 0], [0, 0], [1.0, 2.0], [0.5, 1.0]]), F, 0.3)


def test_asymptotic_state_eq21_22(rng):
    F = Graph.path(2).grounded(7.0)
    alpha = 0.4
    H, Q = consensus_matrices(F, alpha)
    delta, gamma = rng.normal(size=2), rng.normal(size=2)
    y_inf = -np.linalg.solve(H, Q @ np.concatenate((delta, gamma)))
    np.testing.assert_allclose(y_inf, np.concatenate((delta + alpha * gamma, [0, 0])), atol=1e-12)
    # and the simulated linear closed loop gets there (eq. 22 for gamma = 0)
    leg = sl.load_leg("inverted")
    step = np.array([0.94 * PI, 0.06 * PI])
    F200 = Graph.path(2).grounded(200.0)
    res = linear_response(
        leg, F200, 0.3, lambda t: (step, np.zeros(2)), np.array([PI, 0, 0, 0]), 6.0
    )
    np.testing.assert_allclose(res.y[-1], [0.94 * PI, 0.06 * PI, 0, 0], atol=1e-8)


# --------------------------------------------------------------------- modes
def test_exact_mode_is_the_consensus_dynamics(rng):
    """Plant acceleration under the exact-mode torque = -F (x - delta) - alpha F (xdot - gamma)."""
    for name, options in (("inverted", {}), ("fixed", {}), ("human", {"ankle_joint": True})):
        leg = sl.load_leg(name, **options)
        n = leg.nv
        F, alpha = Graph.path(n).grounded(30.0), 0.5
        delta, gamma = rng.normal(size=n), rng.normal(size=n)
        ctl = ConsensusController(leg, F, alpha, lambda t, d=delta, g=gamma: (d, g), mode="exact")
        T = ctl.agents.T
        for _ in range(10):
            q, v = rng.uniform(-0.5, 0.5, n), rng.uniform(-1, 1, n)
            if leg.stop is not None:
                q[leg.stop.index] = leg.stop.stop_position + 0.02 * leg.stop.direction
            tau = ctl(0.0, q, v)
            xddot = T @ leg.forward_dynamics(q, v, tau)
            x, xdot = ctl.agents.positions(q), T @ v
            want = -F @ (x - delta) - alpha * F @ (xdot - gamma)
            np.testing.assert_allclose(xddot, want, atol=1e-8 * (1 + np.abs(want).max()))


def test_relinearize_matches_consensus_to_second_order():
    leg = sl.load_leg("inverted")
    F, alpha = Graph.path(2).grounded(200.0), 0.3
    target = np.array([PI + 0.05, 0.02])
    ctl = ConsensusController(leg, F, alpha, lambda t: (target, np.zeros(2)))
    T = ctl.agents.T
    errs = []
    for eps in (1e-1, 1e-2):
        q = np.array([eps, -eps])
        v = np.zeros(2)
        ctl._tau_applied = ctl.tau_ref  # operating torque: the default point's
        tau = ctl(0.0, q, v)
        x = ctl.agents.positions(q)
        want = -F @ (x - target)
        errs.append(np.abs(T @ leg.forward_dynamics(q, v, tau) - want).max())
    assert errs[1] < errs[0] / 50  # O(eps^2): a factor 100 for a factor 10


def test_seed001_nonlinear_step_reaches_the_target():
    runs = {
        m: run_consensus(ConsensusSetup(scenario="step", mode=m, initial="offset"))
        for m in ("relinearize", "exact")
    }
    exact = runs["exact"].summary["step"]
    relin = runs["relinearize"].summary["step"]
    for i in ("0", "1"):
        assert exact[i]["steady_state_error"] < 1e-6
        assert relin[i]["steady_state_error"] < 5e-3  # bounded, not zero: the dropped affine term
        assert exact[i]["settling_time_2pct_s"] < 2.0
    assert runs["exact"].x[-1] == pytest.approx([0.9 * PI, 0.05 * PI], abs=1e-6)


def test_saturation_breaks_stability():
    ok = run_consensus(ConsensusSetup(scenario="step", initial="offset", torque_limit=60.0))
    bad = run_consensus(ConsensusSetup(scenario="step", initial="offset", torque_limit=8.0))
    assert ok.summary["step"]["0"]["steady_state_error"] < 5e-3
    assert bad.summary["step"]["0"]["steady_state_error"] > 1.0  # the support leg falls
    assert bad.summary["solver"]["saturated_steps"] > 1000


@pytest.mark.parametrize("graph", ["path", "complete"])
def test_three_joint_human_leg(graph):
    run = run_consensus(ConsensusSetup(leg="human", ankle=True, graph=graph, scenario="step"))
    assert len(run.agents.names) == 3
    for i in ("0", "1", "2"):
        assert run.summary["step"][i]["steady_state_error"] < 5e-3


def test_gait_scenario_on_the_swing_leg_engages_the_stop():
    run = run_consensus(ConsensusSetup(leg="fixed", scenario="gait", mode="exact"))
    assert run.activations  # the knee stop engages
    assert max(run.summary["max_error"]) < 0.3  # lags the gait (no acceleration feedforward)


def test_cli_consensus(tmp_path, capsys):
    out = tmp_path / "c"
    assert main(["consensus", "--mode", "linear", "--no-figures", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "theta_ankle" in text and "theta_hip" in text
    s = json.loads((out / "summary.json").read_text())
    assert s["solver"]["closed_loop_minus_H"] < 1e-9
    assert s["step"]["0"]["steady_state_error"] < 1e-6
    assert main(["consensus", "--beta", "-1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "argument --beta: must be in" in err and "\n" not in err


def test_controller_and_leg_copy_and_pickle():
    """Work-space views are rebuilt: copies compute the same gains on their own data."""
    import copy
    import pickle

    leg = sl.load_leg("fixed")
    F = Graph.path(2).grounded(200.0)
    ctl = ConsensusController(leg, F, 0.3, _zero_target)
    q, v, tau = np.array([0.1, 0.01]), np.array([0.3, 0.5]), np.array([0.2, -0.1])
    expected = ctl.gain_matrix(q, v, tau)
    for other in (copy.deepcopy(ctl), pickle.loads(pickle.dumps(ctl))):
        assert other._d is not ctl._d
        np.testing.assert_array_equal(other.gain_matrix(q, v, tau), expected)
        np.testing.assert_array_equal(other.gain_matrix(-q, v, tau), ctl.gain_matrix(-q, v, tau))


def _zero_target(t):
    return np.zeros(2), np.zeros(2)
