"""The tutorial of docs/oracle.md (examples/oracle_tutorial.py) and qdecomp.check.

The tutorial's learner is deterministic given its seeds (numpy's default_rng), so these
verdicts are fixed; what they assert was derived by hand: with gamma = 1/2 and the rewards of
the tutorial's model, Q~_first(s0) = (2, 0), Q~_second(s0) = (1.75, 3.5) (stay: 0 + 3.5 / 2), Q~_second(s1) =
(1, 1), Q~_first(s1) = (0, 0). Swapping the components makes Q_first(s0, leave) learn 3.5;
leaving Q(T, .) at its initial value 1 adds gamma * 1 = 0.5 to each entry leading into T.
"""

import importlib.util
import os

import numpy as np
import pytest

import qdecomp

ROOT = os.environ.get("QDECOMP_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))


@pytest.fixture(scope="module")
def tutorial():
    spec = importlib.util.spec_from_file_location(
        "oracle_tutorial", os.path.join(ROOT, "examples", "oracle_tutorial.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_references_are_the_hand_values(tutorial):
    r = qdecomp.solve(tutorial.make_model(), exact=True)
    q = r["selfish"]["q"]
    assert list(q[0, 0]) == [2, 0] and list(q[1, 0]) == [1.75, 3.5]
    assert list(q[0, 1]) == [0, 0] and list(q[1, 1]) == [1, 1]


def test_the_correct_learner_passes_and_each_bug_is_caught(tutorial):
    model = tutorial.make_model()
    ok = qdecomp.check(model, tutorial.tables(), "selfish", allowance=0.01)
    assert ok["passed"] and ok["counts"]["fail"] == 0 and ok["closer_to"] == "Q~_j"
    # without an allowance the correct learner is (rightly) not yet at its limit
    assert not qdecomp.check(model, tutorial.tables(), "selfish")["passed"]

    sarsa = qdecomp.check(model, tutorial.tables("sarsa-target"), "selfish", allowance=0.01)
    assert not sarsa["passed"]
    assert sarsa["closer_to"] == "Q*_j"
    assert sarsa["status"][0, 0, 0] == "fail"  # (first, s0, stay): its own optimum is 2

    swapped = qdecomp.check(model, tutorial.tables("swapped-components"), "selfish",
                            allowance=0.01)
    assert swapped["counts"]["fail"] == 8
    assert swapped["mean"][0, 0, 1] == pytest.approx(3.5, abs=0.01)

    terminal = qdecomp.check(model, tutorial.tables("terminal-not-zeroed"), "selfish",
                             allowance=0.01)
    assert not terminal["passed"]
    assert terminal["mean"][0, 1, 0] == pytest.approx(0.5, abs=0.01)  # 0 + gamma * 1
    assert any("interval half-width" in f for f in terminal["failures"])


def test_check_arguments_and_single_runs(tutorial):
    model = tutorial.make_model()
    one = tutorial.learn(0)
    r = qdecomp.check(model, one, "selfish")
    assert r["runs"] == 1 and r["passed"]
    assert r["tolerance"] == pytest.approx(0.035)  # 1e-2 * max(1, 3.5)
    with pytest.raises(qdecomp.InputError, match="shape"):
        qdecomp.check(model, np.zeros((2, 2, 2)), "selfish")
    with pytest.raises(qdecomp.InputError, match="against"):
        qdecomp.check(model, one, "best")
    with pytest.raises(qdecomp.InputError, match="alpha"):
        qdecomp.check(model, tutorial.tables(), alpha=2)
    with pytest.raises(qdecomp.InputError, match="needs a policy"):
        qdecomp.check(model, one, "policy")
    # the values of a policy: always leave; every entry of a table equal to them passes
    ev = qdecomp.solve(model, "evaluate", policy=[1, 0, 0])["evaluate"]["q"]
    tables = np.nan_to_num(ev, nan=0.0)
    assert qdecomp.check(model, tables, "policy", policy=[1, 0, 0])["passed"]
    # unvisited entries (NaN) are not failed, but not judged either: the verdict is INCOMPLETE
    # unless a partial check is asked for, and a check that judged nothing never passes
    partial = tutorial.tables().copy()
    partial[:, 1, 1, :] = np.nan
    p = qdecomp.check(model, partial, "selfish", allowance=0.01)
    assert not p["passed"] and p["verdict"] == "INCOMPLETE" and p["counts"]["unvisited"] == 2
    assert p["not_judged"].startswith("not judged: 2 of 8 entries")
    assert p["status"][1, 1, 0] == "unvisited"
    p = qdecomp.check(model, partial, "selfish", allowance=0.01, partial=True)
    assert p["passed"] and p["verdict"] == "PASS (partial)" and p["counts"]["pass"] == 6
    nothing = np.full_like(partial, np.nan)
    for part in (False, True):
        p = qdecomp.check(model, nothing, "selfish", partial=part)
        assert not p["passed"] and p["verdict"] == "NOTHING JUDGED"
    # visit counts must be finite integers >= 0 (a NaN or negative count judged nothing)
    for bad in (-1.0, np.nan, np.inf, 2.5):
        v = np.full(partial.shape, 50.0)
        v[0, 0, 0, 0] = bad
        with pytest.raises(qdecomp.InputError, match="visit count at flat index 0"):
            qdecomp.check(model, tutorial.tables(), visits=v)


def test_cli_check_reads_numpy_files(tutorial, tmp_path):
    """`qdecomp check --tables FILE.npy` on files written by numpy itself (np.save), with the
    same verdicts as qdecomp.check."""
    import subprocess
    cli = os.environ.get("QDECOMP_CLI", os.path.join(ROOT, "build", "qdecomp"))
    model = tutorial.make_model()
    qdm = tmp_path / "m.qdm"
    model.write(str(qdm))
    good, bad = tutorial.tables(), tutorial.tables("sarsa-target")
    np.save(tmp_path / "good.npy", good)
    np.save(tmp_path / "bad.npy", bad.astype(np.float32))  # float32 is read too
    visits = np.full(good.shape, 100.0)
    np.save(tmp_path / "visits.npy", visits)
    run = lambda *a: subprocess.run([cli, "check", str(qdm), *a], capture_output=True, text=True)
    ok = run("--tables", str(tmp_path / "good.npy"), "--allowance", "0.01", "--visits",
             str(tmp_path / "visits.npy"))
    assert ok.returncode == 0, ok.stdout + ok.stderr
    assert "verdict: PASS" in ok.stdout
    fail = run("--tables", str(tmp_path / "bad.npy"), "--allowance", "0.01")
    assert fail.returncode == 1
    assert "closer to: Q*_j" in fail.stdout
    np.save(tmp_path / "wrong.npy", good[:, :, :2, :])
    wrong = run("--tables", str(tmp_path / "wrong.npy"))
    assert wrong.returncode == 2 and "shape (10, 2, 2, 2)" in wrong.stderr
    np.save(tmp_path / "fortran.npy", np.asfortranarray(good))
    fortran = run("--tables", str(tmp_path / "fortran.npy"))
    assert fortran.returncode == 2 and "fortran_order" in fortran.stderr


def test_check_trace_from_python(tmp_path):
    """qdecomp.check_trace on a conformance trace (passes) and on the same trace relabelled as
    another method (the first wrong update and its reason)."""
    conf = os.path.join(ROOT, "tests", "data", "conformance")
    model = qdecomp.read_model(os.path.join(ROOT, "tests", "data", "models",
                                            "unavailable_action.qdm"))
    path = os.path.join(conf, "unavailable_local-sarsa.trace")
    ok = qdecomp.check_trace(model, path)
    assert ok["passed"] and ok["steps"] == 60
    text = open(path).read().replace("method=local-sarsa", "method=local-q", 1)
    bad = qdecomp.check_trace(model, text)
    assert not bad["passed"]
    assert "Sarsa's target" in bad["why"]
    with pytest.raises(qdecomp.InputError, match="qdecomp-trace 1"):
        qdecomp.check_trace(model, "not a trace\n")


def test_cli_check_reads_npz_files(tutorial, tmp_path):
    """`qdecomp check --tables FILE.npz` on numpy.savez files (tables and visits in one file);
    numpy.savez_compressed is refused with a clear message."""
    import subprocess
    cli = os.environ.get("QDECOMP_CLI", os.path.join(ROOT, "build", "qdecomp"))
    qdm = tmp_path / "m.qdm"
    tutorial.make_model().write(str(qdm))
    good = tutorial.tables()
    np.savez(tmp_path / "g.npz", tables=good, visits=np.full(good.shape, 50.0))
    r = subprocess.run([cli, "check", str(qdm), "--tables", str(tmp_path / "g.npz"),
                        "--allowance", "0.01"], capture_output=True, text=True)
    assert r.returncode == 0 and "verdict: PASS" in r.stdout, r.stdout + r.stderr
    np.savez(tmp_path / "s.npz", tables=tutorial.tables("sarsa-target"))
    r = subprocess.run([cli, "check", str(qdm), "--tables", str(tmp_path / "s.npz"),
                        "--allowance", "0.01"], capture_output=True, text=True)
    assert r.returncode == 1 and "closer to: Q*_j" in r.stdout
    np.savez_compressed(tmp_path / "c.npz", tables=good)
    r = subprocess.run([cli, "check", str(qdm), "--tables", str(tmp_path / "c.npz")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "savez_compressed" in r.stderr
    np.savez(tmp_path / "n.npz", other=good)
    r = subprocess.run([cli, "check", str(qdm), "--tables", str(tmp_path / "n.npz")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "member 'other.npy'" in r.stderr
    np.savez(tmp_path / "v.npz", visits=np.full(good.shape, 50.0))
    r = subprocess.run([cli, "check", str(qdm), "--tables", str(tmp_path / "v.npz")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "no array 'tables'" in r.stderr
    # a bit flipped in a member's data: numpy refuses it ("Bad CRC-32"), so does qdecomp
    raw = bytearray((tmp_path / "g.npz").read_bytes())
    at = raw.index(b"\x93NUMPY") + 200
    raw[at] ^= 0x40
    (tmp_path / "flip.npz").write_bytes(bytes(raw))
    r = subprocess.run([cli, "check", str(qdm), "--tables", str(tmp_path / "flip.npz")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "bad CRC-32" in r.stderr, r.stderr
    # nothing judged (every value NaN) is no pass, --partial or not
    np.save(tmp_path / "nan.npy", np.full(good.shape, np.nan))
    for extra in ([], ["--partial"]):
        r = subprocess.run([cli, "check", str(qdm), "--tables", str(tmp_path / "nan.npy")] + extra,
                           capture_output=True, text=True)
        assert r.returncode == 1 and r.stdout.startswith("not judged: all 8 entries"), r.stdout
        assert "verdict: NOTHING JUDGED" in r.stdout


def test_check_finite_judges_the_tutorial_learner_before_its_limit(tutorial):
    """The tutorial's numpy learner (an independent implementation) and qdecomp's local Q with
    the same settings (alpha = 1/n^0.7, epsilon = 0.5, Q_0 = 1, start s0, episodes of at most
    20 steps, truncations bootstrapping) have the same law after 300 steps: the check passes.
    False failures: the two samples (seeds 0..19 of numpy's generator, runs 0..29 of qdecomp's
    root seed 1) are independent draws of one law, so the family-wise probability of a false
    failure is at most alpha = 1e-6 (Welch, Bonferroni, normal approximation per entry); the
    seeds are fixed, so the outcome is deterministic. Each of the three bugs changes the law and
    fails."""
    model = tutorial.make_model()
    settings = dict(step_size="visit-count:1:0.7", exploration="constant:0.5", initial_q=1,
                    max_episode_steps=20, start_states=[0], alpha=1e-6)
    good = np.stack([tutorial.learn(seed, steps=300) for seed in range(20)])
    r = qdecomp.check_finite(model, good, "local-q", 300, **settings)
    assert r["passed"], r["statement"]
    assert r["counts"]["pass"] >= 4 and r["p"].shape == (2, 3, 2)
    for bug in ("sarsa-target", "swapped-components", "terminal-not-zeroed"):
        bad = np.stack([tutorial.learn(seed, steps=300, bug=bug) for seed in range(20)])
        r = qdecomp.check_finite(model, bad, "local-q", 300, **settings)
        assert not r["passed"] and r["counts"]["fail"] >= 1, bug
    # the settings are checked as the CLI checks them, named as Python spells them
    with pytest.raises(qdecomp.InputError, match="^step_size: "):
        qdecomp.check_finite(model, good, "local-q", 300, step_size="sometimes")
    with pytest.raises(qdecomp.InputError, match="^initial_q: "):
        qdecomp.check_finite(model, good, "local-q", 300, initial_q="1e-400")
    with pytest.raises(qdecomp.InputError, match="^start_states: no state 'nowhere'"):
        qdecomp.check_finite(model, good, "local-q", 300, start_states=["nowhere"])
    # a global learner has one table per run: K tables are refused, naming both counts
    with pytest.raises(qdecomp.InputError, match="your tables have 2 table.s. per run, the "
                                                 "method has 1"):
        qdecomp.check_finite(model, good, "global-q", 300)
