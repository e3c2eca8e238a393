"""`qdecomp solve --format npz` and `--format json` (docs/cli.md, "JSON schema", "npz"), read
the way a user reads them (numpy.load, json.load), checked against the CLI's own exact run:
every double lies within its own bound of the exact value, the two formats hold the same
doubles, and entries that do not exist are NaN (npz) or absent (JSON)."""

import csv
import io
import json
import os
import subprocess
from fractions import Fraction

import numpy as np
import pytest

ROOT = os.environ.get("QDECOMP_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("QDECOMP_CLI", os.path.join(ROOT, "build", "qdecomp"))


def run(*args):
    r = subprocess.run([CLI, *args], capture_output=True, text=True)
    assert r.returncode in (0, 1), r.stderr
    return r.stdout


def models(tmp_path):
    out = [os.path.join(ROOT, "tests", "data", "models", m)
           for m in ("unavailable_action.qdm", "three_components.qdm", "policy_flip.qdm")]
    gen = tmp_path / "random.qdm"
    run("generate", "random", "--states", "12", "--actions", "3", "--successors", "3",
        "--components", "2", "--seed", "11", "--terminals", "2", "-o", str(gen))
    return out + [str(gen)]


def exact_values(model):
    """{(section, quantity, component, state, action): Fraction} from the exact CSV."""
    rows = csv.DictReader(io.StringIO(run("solve", model, "--exact", "--format", "csv")))
    return {(r["section"], r["quantity"], r["component"], r["state"], r["action"]):
            Fraction(r["value"]) for r in rows if r["value"]}


@pytest.mark.parametrize("index", range(4))
def test_npz_and_json_hold_the_same_certified_doubles(tmp_path, index):
    model = models(tmp_path)[index]
    npz_path = tmp_path / "out.npz"
    run("solve", model, "--format", "npz", "-o", str(npz_path))
    z = np.load(npz_path)
    j = json.loads(run("solve", model, "--format", "json"))
    exact = exact_values(model)
    assert str(z["schema"]) == "qdecomp-solve-npz 1"
    assert j["schema"] == "qdecomp-solve" and j["version"] == 1
    states, actions = list(z["state_names"]), list(z["action_names"])
    comps = list(z["component_names"])
    assert states == j["model"]["state_names"] and actions == j["model"]["action_names"]
    assert comps == j["model"]["component_names"]
    S, A, K = len(states), len(actions), len(comps)
    avail = z["available"]
    assert avail.shape == (S, A)
    assert z["Q_star"].shape == (S, A) and z["Q_tilde_j"].shape == (K, S, A)
    assert np.array_equal(np.isnan(z["Q_star"]), ~avail)
    assert np.array_equal(np.isnan(z["Q_tilde_j"]), np.broadcast_to(~avail, (K, S, A)))
    assert list(z["pi_star"]) == [
        -1 if z["terminal"][s] else next(p["action"] for p in j["optimal"]["policy"]
                                         if p["state"] == s) for s in range(S)]

    exact_arithmetic = str(z["arithmetic"]) == "exact"  # --method auto may answer exactly

    def same(npz_value, json_value, npz_bound, key):
        # the same double in both; in double the JSON bound is the npz bound rounded up (3
        # digits); in exact arithmetic the JSON's is 0 (the bound of its exact text) and the
        # npz's the rounding error of the double
        assert npz_value == json_value["decimal"]
        if exact_arithmetic:
            assert json_value["bound"] == 0 and Fraction(json_value["exact"]) == exact[key]
        else:
            assert json_value["bound"] is not None and json_value["bound"] >= npz_bound
        if np.isfinite(npz_bound):
            err = abs(Fraction(float(npz_value)) - exact[key])
            assert err <= Fraction(float(npz_bound)), key

    checked = 0
    for row in j["optimal"]["q"]:
        s, a = row["state"], row["action"]
        sn, an = states[s], actions[a]
        same(z["Q_star"][s, a], row["Q"], z["Q_star_bound"], ("optimal", "Q*", "total", sn, an))
        for c in range(K):
            same(z["Q_star_j"][c, s, a], row["Q_j"][c], z["Q_star_j_bound"][c],
                 ("optimal", "Q*_j", comps[c], sn, an))
        checked += 1
    for row in j["selfish"]["q"]:
        s, a = row["state"], row["action"]
        for c in range(K):
            same(z["Q_tilde_j"][c, s, a], row["Q_j"][c], z["Q_tilde_j_bound"][c],
                 ("selfish", "Q~_j", comps[c], states[s], actions[a]))
    for row in j["selfish"]["policy_values"]:
        s = row["state"]
        for c in range(K):
            same(z["V_pi_tilde_j"][c, s], row["V_j"][c], z["V_pi_tilde_j_bound"][c],
                 ("selfish", "V^pi~_j", comps[c], states[s], ""))
    assert checked == int(avail.sum())
    certs = json.loads(str(z["certificates"]))
    assert certs["optimal"]["certificate_total"] == j["optimal"]["certificate_total"]


def test_npz_needs_a_file_and_all_states(tmp_path):
    model = models(tmp_path)[0]
    r = subprocess.run([CLI, "solve", model, "--format", "npz"], capture_output=True, text=True)
    assert r.returncode == 2 and "needs -o FILE" in r.stderr
    r = subprocess.run([CLI, "solve", model, "--format", "npz", "--states", "0", "-o",
                        str(tmp_path / "x.npz")], capture_output=True, text=True)
    assert r.returncode == 2 and "--states" in r.stderr
    assert not (tmp_path / "x.npz").exists()


def test_npz_of_an_evaluated_policy(tmp_path):
    """examples/illusion.qdm under stay/leave with probability 1/2 each (values derived in
    tests/cli/solve_output_test.cpp): V_first(s0) = 2/3, V_second(s0) = 2, Q_first = (4/3, 0),
    Q_second = (1, 3)."""
    policy = tmp_path / "half.qdp"
    policy.write_text("qdecomp-policy 1\nstates 2\nactions 2\np s0 stay 1/2\np s0 leave 1/2\n")
    out = tmp_path / "e.npz"
    run("solve", os.path.join(ROOT, "examples", "illusion.qdm"), "--what", "evaluate",
        "--policy", str(policy), "--format", "npz", "-o", str(out))
    z = np.load(out)
    b = z["Q_pi_j_bound"] + 2.3e-16  # the bound, plus the rounding of 4/3 and 2/3 to doubles
    assert z["Q_pi_j"].shape == (2, 2, 2) and z["V_pi_j"].shape == (2, 2)
    for (j, s, a), want in {(0, 0, 0): 4 / 3, (0, 0, 1): 0, (1, 0, 0): 1, (1, 0, 1): 3}.items():
        assert abs(z["Q_pi_j"][j, s, a] - want) <= b[j]
    assert abs(z["V_pi_j"][0, 0] - 2 / 3) <= b[0] and abs(z["V_pi_j"][1, 0] - 2) <= b[1]
    assert np.isnan(z["Q_pi_j"][0, 1, 0])  # the terminal state has no actions
    assert "Q_star" not in z.files
