"""Tests of the Python module (docs/python.md). Run by ctest (test `python`) with
PYTHONPATH=build/python; by hand:
    PYTHONPATH=build/python /usr/bin/python3 -m pytest -q python/tests

Expected values are derived by hand in the comments (exact rationals), or are the exact
solver's own values read another way (the .qdm file, the CLI), which checks the bindings'
layouts and conversions, not the solver.
"""

import json
import os
import subprocess
from fractions import Fraction

import numpy as np
import pytest

import qdecomp

ROOT = os.environ.get("QDECOMP_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("QDECOMP_CLI", os.path.join(ROOT, "build", "qdecomp"))


def illusion_arrays():
    """examples/illusion.qdm as arrays: s0 --stay--> s0 (reward (1, 0)), s0 --leave--> T
    (reward (0, 3)), gamma 1/2, T terminal."""
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = 1.0  # stay
    P[1, 0, 1] = 1.0  # leave
    R = np.zeros((2, 2, 2))
    R[0, 0] = [1, 0]
    R[0, 1] = [0, 3]
    return P, R


def test_illusion_from_arrays_exact():
    P, R = illusion_arrays()
    m = qdecomp.from_arrays(P, R, 0.5, terminal=[1], components=["first", "second"],
                            actions=["stay", "leave"], states=["s0", "T"])
    assert (m.num_states, m.num_actions, m.num_components) == (2, 2, 2)
    assert m.gamma == Fraction(1, 2)
    assert list(m.terminal) == [False, True]
    r = qdecomp.solve(m, exact=True)
    # Q*(s0, stay) = 1 + V*(s0)/2, Q*(s0, leave) = 3: V* = 3 (leave; staying forever gives 2)
    assert list(r["optimal"]["q"][0]) == [Fraction(5, 2), Fraction(3)]
    assert r["optimal"]["policy"][0] == 1
    assert r["optimal"]["q"][1, 0] is None  # terminal: no actions
    # Q*_j = Q_j of pi* (leave): first (1, 0), second (3/2, 3)
    assert list(r["optimal_components"]["q"][0, 0]) == [Fraction(1), Fraction(0)]
    assert list(r["optimal_components"]["q"][1, 0]) == [Fraction(3, 2), Fraction(3)]
    # Q~_first: stay forever, 1/(1 - 1/2) = 2 and leave 0; Q~_second = (3/2, 3); the sums
    # (7/2, 3) make pi~ stay, whose true value is (2, 0): loss V* - 2 = 1
    s = r["selfish"]
    assert list(s["q"][0, 0]) == [Fraction(2), Fraction(0)]
    assert list(s["q"][1, 0]) == [Fraction(3, 2), Fraction(3)]
    assert s["policy"][0] == 0
    assert s["policy_v"][0, 0] == 2 and s["policy_v"][1, 0] == 0
    assert s["loss"][0] == 1
    assert r["optimal"]["certificate"]["accuracy"] == "exact"


def test_double_values_lie_within_their_certificates():
    P, R = illusion_arrays()
    m = qdecomp.from_arrays(P, R, 0.5, terminal=[1])
    ex = qdecomp.solve(m, exact=True)
    db = qdecomp.solve(m, tolerance=1e-12)
    for part, bound in (("optimal", db["optimal"]["certificate"]["bound"]),
                        ("selfish", max(db["selfish"]["bound"]))):
        assert db[part]["certificate"]["meets_request"]
        exact = ex[part]["q"]
        approx = db[part]["q"]
        for idx in np.ndindex(exact.shape):
            if exact[idx] is None:
                assert np.isnan(approx[idx])
            else:
                assert abs(approx[idx] - float(exact[idx])) <= bound + 1e-300


def test_the_qdm_file_and_the_arrays_are_one_model(tmp_path):
    P, R = illusion_arrays()
    m = qdecomp.from_arrays(P, R, 0.5, terminal=[1], components=["first", "second"],
                            actions=["stay", "leave"], states=["s0", "T"], name="illusion")
    f = qdecomp.read_model(os.path.join(ROOT, "examples", "illusion.qdm"))
    a = qdecomp.solve(m, exact=True)
    b = qdecomp.solve(f, exact=True)
    for part in ("optimal", "optimal_components", "selfish"):
        assert (a[part]["q"] == b[part]["q"]).all()
    # and written back, the CLI reads it and gives the same Q~ (json: exact strings)
    path = tmp_path / "m.qdm"
    m.write(str(path), comment="from test_module.py")
    out = subprocess.run([CLI, "solve", str(path), "--exact", "--format", "json"],
                         capture_output=True, text=True, check=True)
    assert json.loads(out.stdout)["model"]["gamma"]["exact"] == "1/2"
    assert qdecomp.read_model(str(path)).num_transitions == 2


def test_floats_are_their_shortest_decimals_and_rows_must_sum_to_one():
    # 0.1 + 0.2 + 0.7 as decimals is exactly 1 (in binary it is not)
    P = np.zeros((1, 4, 4))
    P[0, 0, 1:] = [0.1, 0.2, 0.7]
    R = np.zeros((4, 1, 1))
    m = qdecomp.from_arrays(P, R, 0.9, terminal=[1, 2, 3])
    assert m.num_transitions == 3
    # 1/3 three times sums to 1 - 1e-16 as decimals: refused, naming the row
    P[0, 0, 1:] = 1.0 / 3
    with pytest.raises(qdecomp.InputError, match=r"row \(s=0, a=0\).*not exactly 1"):
        qdecomp.from_arrays(P, R, 0.9, terminal=[1, 2, 3])
    with pytest.raises(ValueError):  # InputError is a ValueError
        qdecomp.from_arrays(P, R, 0.9, terminal=[1, 2, 3])
    m = qdecomp.from_arrays(P, R, 0.9, terminal=[1, 2, 3], snap=True)
    assert "1 rows snapped" in m.conversion_report
    # exact input needs no snapping
    Pe = np.zeros((1, 4, 4), dtype=object)
    Pe[:] = Fraction(0)
    Pe[0, 0, 1:] = Fraction(1, 3)
    assert qdecomp.from_arrays(Pe, R, Fraction(9, 10), terminal=[1, 2, 3]).num_transitions == 3


@pytest.mark.parametrize("bad, message", [
    (dict(gamma=1.5), "gamma"),
    (dict(gamma=float("nan")), "gamma"),
    (dict(R=np.zeros((2, 2))), "R: 2 dimensions"),
    (dict(R=np.zeros((3, 2, 1))), r"R: shape \(3, 2, 1\)"),
    (dict(P=np.zeros((2, 2, 3))), "P: shape"),
    (dict(terminal=[5]), r"terminal\[0\]"),
    (dict(components=["a", "b", "c"]), "3 names for 2"),
])
def test_bad_input_is_refused_with_what_and_where(bad, message):
    P, R = illusion_arrays()
    args = dict(P=P, R=R, gamma=0.5, terminal=[1])
    args.update(bad)
    with pytest.raises(qdecomp.InputError, match=message):
        qdecomp.from_arrays(args.pop("P"), args.pop("R"), args.pop("gamma"), **args)


def test_nan_reward_is_refused():
    P, R = illusion_arrays()
    R[0, 1, 1] = np.nan
    with pytest.raises(qdecomp.InputError, match="NaN"):
        qdecomp.from_arrays(P, R, 0.5, terminal=[1])


def test_csr_triples_and_duplicates():
    # action 0 of state 0 as CSR: two entries to state 0 of 1/4 each (summed: 1/2) and one to
    # the terminal state 1 of 1/2; reward 2 per step: Q = 2 + (1/2)(1/2) Q  =>  Q = 8/3
    data = np.array([0.25, 0.25, 0.5])
    indices = np.array([0, 0, 1])
    indptr = np.array([0, 3, 3])
    R = np.zeros((2, 1, 1))
    R[0, 0, 0] = 2
    m = qdecomp.from_arrays([(data, indices, indptr)], R, 0.5, terminal=[1])
    assert "1 merged" in m.conversion_report
    assert qdecomp.solve(m, exact=True)["optimal"]["q"][0, 0] == Fraction(8, 3)
    with pytest.raises(qdecomp.InputError, match="CSR"):
        qdecomp.from_arrays([(data, indices, np.array([0, 3]))], R, 0.5, terminal=[1])
    # per-transition rewards differ between the duplicates: 4 and 8, merged to the
    # probability-weighted mean (1/4 * 4 + 1/4 * 8) / (1/2) = 6; Q = 1/2 * 6 + 1/4 Q => Q = 4,
    # given as CSR-aligned rewards and through the Gymnasium path
    c = qdecomp.from_arrays([(data, indices, indptr)], [np.array([[4.0], [8.0], [0.0]])], 0.5,
                            terminal=[1])
    assert qdecomp.solve(c, exact=True)["optimal"]["q"][0, 0] == 4
    with pytest.raises(qdecomp.InputError, match=r"R\[0\]: shape"):
        qdecomp.from_arrays([(data, indices, indptr)], [np.zeros((2, 1))], 0.5, terminal=[1])
    gym = {0: {0: [(0.25, 0, 4.0, False), (0.25, 0, 8.0, False), (0.5, 1, 0.0, True)]},
           1: {0: [(1.0, 1, 0.0, True)]}}
    g = qdecomp.from_gym(gym, 0.5)
    assert "1 merged" in g.conversion_report
    assert "1 leaving terminal states dropped" in g.conversion_report
    # Q(0) = 1/2 * 6 + 1/2 * (1/2) Q(0)  =>  Q(0) = 3 / (3/4) = 4
    assert qdecomp.solve(g, exact=True)["optimal"]["q"][0, 0] == 4


def test_gym_dictionary_with_vector_rewards_and_string_keys():
    # a FrozenLake-like corridor 0 -> 1 -> 2 (goal, terminated); action 0 moves right with
    # probability 0.8 and stays with 0.2; rewards (time cost, goal): (-1, 0) per step, (-1, 10)
    # into the goal. gamma = 1. V(1) = 0.8 * 9 + 0.2 (-1 + V(1)) => 0.8 V(1) = 7.0 => V(1) = 35/4;
    # V(0) = 0.8 (-1 + V(1)) + 0.2 (-1 + V(0)) => 0.8 V(0) = -1 + 0.8 * 35/4 = 6 => V(0) = 15/2.
    P = {"0": {"0": [[0.8, 1, [-1, 0], False], [0.2, 0, [-1, 0], False]]},
         "1": {"0": [[0.8, 2, [-1, 10], True], [0.2, 1, [-1, 0], False]]},
         "2": {"0": [[1.0, 2, [0, 0], True]]}}
    m = qdecomp.from_gym(P, 1, components=["time", "goal"])
    assert list(m.terminal) == [False, False, True]
    r = qdecomp.solve(m, exact=True)
    assert r["optimal"]["v"][0] == Fraction(15, 2)
    assert r["optimal"]["v"][1] == Fraction(35, 4)
    # components: time V_time(1) = -1/0.8 = -5/4, goal 0.8 * 10 / 0.8 = 10, sum 35/4
    assert r["optimal_components"]["v"][0, 1] == Fraction(-5, 4)
    assert r["optimal_components"]["v"][1, 1] == 10
    d = qdecomp.solve(m)
    assert abs(d["optimal"]["v"][0] - 7.5) <= d["optimal"]["certificate"]["bound"]
    bad = {0: {0: [(1.0, 1, 0.0, True)]}, 1: {0: [(1.0, 1, 0.0, False)]}}
    with pytest.raises(qdecomp.InputError, match="reached both"):
        qdecomp.from_gym(bad, 0.9)
    with pytest.raises(qdecomp.InputError, match=r"P\[0\]\[0\]\[0\]: expected"):
        qdecomp.from_gym({0: {0: [(1.0, 0)]}}, 0.9)


def test_evaluate_a_policy_and_bad_solve_arguments():
    P, R = illusion_arrays()
    m = qdecomp.from_arrays(P, R, 0.5, terminal=[1])
    # always stay: Q_first(s0, stay) = 2, Q_first(s0, leave) = 0 + 0 (T is terminal)
    e = qdecomp.solve(m, "evaluate", exact=True, policy=[0, -1])
    assert e["evaluate"]["q"][0, 0, 0] == 2 and e["evaluate"]["q"][1, 0, 1] == 3
    with pytest.raises(qdecomp.InputError, match="needs a policy"):
        qdecomp.solve(m, "evaluate")
    with pytest.raises(qdecomp.InputError, match="what = 'best'"):
        qdecomp.solve(m, "best")
    with pytest.raises(qdecomp.InputError, match="unknown method 'lp' .auto, pi, vi, gs or tvi."):
        qdecomp.solve(m, method="lp")
    # the method asked for and the one used, per part (solvers/references.hpp)
    r = qdecomp.solve(m, "selfish", method="vi")
    assert r["method"] == {"requested": "vi", "optimal": "value iteration",
                           "selfish": "value iteration"}
    assert qdecomp.solve(m, "optimal")["method"]["requested"] == "pi"
    with pytest.raises(qdecomp.InputError):
        qdecomp.read_model(os.path.join(ROOT, "no-such-file.qdm"))


def _canonical(model, tmp_path, name):
    p = tmp_path / f"{name}.qdm"
    model.write(str(p))
    # the canonical text without the comment lines
    return [l for l in p.read_text().splitlines() if not l.startswith("#")]


@pytest.mark.parametrize("exact", [False, True])
def test_arrays_gym_and_npz_round_trips(tmp_path, exact):
    # a random model with a terminal state, read exactly from the CLI's file; through each
    # format and back it must be the same model (the canonical .qdm text is a function of the
    # model)
    path = tmp_path / "r.qdm"
    subprocess.run([CLI, "generate", "random", "--states", "6", "--actions", "3",
                    "--successors", "3", "--components", "2", "--seed", "5", "--terminals", "1",
                    "-o", str(path)], check=True)
    m = qdecomp.read_model(str(path))
    want = _canonical(m, tmp_path, "want")
    arrays = qdecomp.to_arrays(m, exact=exact)
    # the generator's probabilities are fractions (w / W): as floats their shortest decimals do
    # not sum to 1, so the float path is refused unless asked to snap
    if not exact:
        with pytest.raises(qdecomp.InputError, match="not exactly 1"):
            qdecomp.from_arrays(**arrays)
    a = qdecomp.from_arrays(**arrays, snap=not exact)
    gym = qdecomp.to_gym(m, exact=exact)
    g = qdecomp.from_gym(gym, m.gamma, components=m.components, num_actions=m.num_actions,
                         snap=not exact)
    qdecomp.save_npz(m, tmp_path / "m.npz")
    n = qdecomp.load_npz(tmp_path / "m.npz")
    if exact:  # exact numbers: the very same model, names included where the format has them
        assert _canonical(a, tmp_path, "a") == want
        assert _canonical(n, tmp_path, "n") == want
    # every path gives the same exact values (floats through from_arrays are their shortest
    # decimals; the generator's fractions are not, so compare double solutions then)
    ref = qdecomp.solve(m, tolerance=1e-12)
    for other in (a, g, n):
        got = qdecomp.solve(other, tolerance=1e-12)
        for part in ("optimal", "selfish"):
            # 2e-12: the two certified solves; the models differ only by rounding each number
            # to double (2^-53 relative) and, snapped, by |row sum - 1| <= 3 * 2^-53 per row,
            # so by the simulation lemma |dQ| <= (|dR| + gamma |dP|_1 max|V|) / (1 - gamma)
            # ~ 4e-15 max|Q| at gamma = 9/10: 1e-9 max|Q| covers it with a wide margin
            bound = 2e-12 + 1e-9 * np.nanmax(np.abs(ref[part]["q"]))
            assert np.nanmax(np.abs(got[part]["q"] - ref[part]["q"])) <= bound
    assert n.states == m.states and n.gamma == m.gamma
    with pytest.raises(qdecomp.InputError, match="no array"):
        np.savez(tmp_path / "bad.npz", s=np.zeros(1))
        qdecomp.load_npz(tmp_path / "bad.npz")


def test_evaluate_a_stochastic_policy():
    # illusion, pi(stay|s0) = 1/2: Q_first(s0, stay) = 1 + 1/2 V_first(s0) with
    # V_first(s0) = 1/2 Q_first(s0, stay) + 1/2 * 0  =>  Q = 1 + Q/4  =>  Q = 4/3;
    # Q_second(s0, leave) = 3, Q_second(s0, stay) = 1/2 V_second(s0) = 1/2 (1/2 Q + 3/2)
    # => Q = Q/4 + 3/4 => Q = 1
    P, R = illusion_arrays()
    m = qdecomp.from_arrays(P, R, 0.5, terminal=[1])
    pi = [[0.5, 0.5], [0.0, 0.0]]
    e = qdecomp.solve(m, "evaluate", exact=True, policy=pi)["evaluate"]
    assert e["q"][0, 0, 0] == Fraction(4, 3)
    assert e["q"][1, 0, 0] == 1
    d = qdecomp.solve(m, "evaluate", policy=pi)["evaluate"]
    assert abs(d["q"][0, 0, 0] - 4 / 3) <= d["bound"][0]
    with pytest.raises(qdecomp.InputError, match=r"policy\[0\]: .* not exactly 1"):
        qdecomp.solve(m, "evaluate", policy=[[1 / 3, 1 / 3], [0, 0]])
    with pytest.raises(qdecomp.InputError, match="1 rows for 2 states"):
        qdecomp.solve(m, "evaluate", policy=np.zeros((2, 2))[None, 0])


def test_solve_auto_falls_back_like_the_cli():
    """method="auto": value iteration, then policy iteration where it misses the request, as
    `qdecomp solve --method auto` (chain_terminal: gamma = 1, value iteration misses)."""
    m = qdecomp.read_model(os.path.join(ROOT, "tests", "data", "models", "chain_terminal.qdm"))
    r = qdecomp.solve(m, "optimal", method="auto")
    assert r["method"]["requested"] == "auto"
    assert r["method"]["optimal"] == "policy iteration"
    first = r["method"]["optimal_fallback_from"]
    assert not first["meets_request"]
    assert r["optimal"]["certificate"]["meets_request"]
    exact = qdecomp.solve(m, "optimal", exact=True)
    v, bound = r["optimal"]["v"], r["optimal"]["certificate"]["bound"]
    for s, value in enumerate(exact["optimal"]["v"]):
        assert abs(v[s] - float(value)) <= bound


@pytest.mark.parametrize("model", ["three_components.qdm", "positive_loop.qdm"])
def test_certificates_have_the_cli_json_schema(model):
    """One schema (visit_fields, solvers/certificate.hpp): the dict of every certificate has
    the keys of the CLI's JSON certificate, with the same values (a bound not proven: inf
    here, "inf" there; a residual not computed: nan here, null there)."""
    path = os.path.join(ROOT, "tests", "data", "models", model)
    r = subprocess.run([CLI, "solve", path, "--what", "optimal", "--method", "pi",
                        "--format", "json"], capture_output=True, text=True)
    assert r.returncode in (0, 1), r.stderr
    cli = json.loads(r.stdout)["optimal"]["certificate_total"]
    py = qdecomp.solve(qdecomp.read_model(path), what="optimal", method="pi")
    cert = py["optimal"]["certificate"]
    assert set(cert) == set(cli)
    for key, value in cli.items():
        if value == "inf" and key == "bound":
            assert cert[key] == float("inf")
        elif value is None:
            assert np.isnan(cert[key])
        elif key == "message":
            # the same message, naming this module's keywords where the CLI names its flags
            # (mdp/option_names.hpp): a Python user never reads a command-line flag
            assert "--" not in cert[key]
            assert cert[key] == value.replace("--exact", "exact=True").replace(
                "--tolerance", "tolerance"), key
        else:
            assert cert[key] == value, key
