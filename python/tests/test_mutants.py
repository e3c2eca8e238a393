"""The mutant catalogue (docs/oracle.md, "What qdecomp catches, and how"): a plain numpy learner
(examples/numpy_learner.py) that knows nothing of qdecomp, and 17 versions of it with a classic
bug each. The correct learner passes every route (its trace replayed exactly, in process and
from the written text; its tables against the limits); each mutant is caught by the route
named here, with the likely cause check-trace names for it.

False failures: the trace route is exact up to the stated tolerance (no randomness in the
verdict) except for the exploration count, whose false-failure probability is at most 1e-9 by
Freedman's inequality (src/oracle/trace_check.hpp); the seeds are fixed, so the test is
deterministic. The table routes use the confidence statements of docs/oracle.md at alpha =
1e-6 and only assert which limit the tables are closer to, or the permutation of components.
"""

import importlib.util
import os

import numpy as np
import pytest

import qdecomp

ROOT = os.environ.get("QDECOMP_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
spec = importlib.util.spec_from_file_location(
    "numpy_learner", os.path.join(ROOT, "examples", "numpy_learner.py"))
L = importlib.util.module_from_spec(spec)
spec.loader.exec_module(L)

MODEL = qdecomp.from_arrays(L.P, L.R, L.GAMMA, terminal=L.TERMINAL,
                            components=["first", "second"], actions=["stay", "leave", "jump"])
SETTINGS = dict(step_size=f"visit-count:1:{L.OMEGA}", exploration="glie:100", initial_q=5.0,
                max_episode_steps=L.MAX_EPISODE_STEPS, start_states=[0])


RING = L.ring()
RING_MODEL = qdecomp.from_arrays(RING.P, RING.R, RING.gamma, terminal=RING.terminal)


def traced(method, steps=2000, seed=1, bug=None, writer=qdecomp.TraceWriter, world=None):
    model = RING_MODEL if world is RING else MODEL
    settings = dict(SETTINGS)
    epsilon = None
    if bug == "ties-highest":  # greedy decisions while the initial values still tie
        epsilon = 0.1
        settings["exploration"] = "constant:0.1"
    w = writer(model, method, **settings)
    L.run(method, steps, seed, bug=bug, trace=w, world=world or L.WORLD, epsilon=epsilon)
    return w


@pytest.mark.parametrize("method", ["local-q", "local-sarsa", "global-q", "global-sarsa"])
def test_the_correct_learner_passes_every_trace_check(method):
    for world in (None, RING):
        w = traced(method, world=world)
        r = qdecomp.check_trace(RING_MODEL if world else MODEL, w.text())
        assert r["passed"], r["report"]
        assert r["steps"] == 2000 and r["greedy_checked"] > 500 and r["exploration_allowed"] > 0
        # the in-process checker: the same logic, fed step by step, no file
        c = traced(method, writer=qdecomp.TraceChecker, world=world)
        assert c.finish()["passed"]


# mutant -> (method, steps, the likely cause check-trace names, or the kind of mismatch)
CATALOGUE = {
    "sarsa-target": ("local-q", 2000, "Sarsa's target in a Q-learner"),
    "q-target": ("local-sarsa", 2000, "Q-learning's target in Sarsa"),
    "terminal-not-zeroed": ("local-q", 2000, "a terminal value that is not zeroed"),
    "terminal-gamma": ("local-q", 2000, "the terminal target scaled by gamma"),
    "max-unavailable": ("local-q", 2000, "a max over actions unavailable at s'"),
    "swapped": ("local-q", 2000, "rewards of the components swapped"),
    "alpha-off-by-one": ("local-q", 2000, "alpha counted off by one"),
    "alpha-per-state": ("local-q", 2000, "alpha counted per state instead of per state-action"),
    "alpha-per-step": ("local-q", 2000, "alpha counted per step instead of per state-action"),
    # (on the ring, whose 10 states are visited about equally often: on the small world most
    # decisions are made at s0, where per state and per step are nearly the same count)
    "eps-per-step": ("local-q", 5000, "epsilon decayed per step instead of per state visit"),
    "sarsa-a-after-update": ("local-sarsa", 2000, "Sarsa's a' chosen after the update"),
    "double-terminal-update": ("local-q", 2000, "an update applied twice"),
    "reset-keeps-state": ("local-q", 2000, "an episode reset that keeps the last state"),
    "ties-highest": ("local-q", 2000, "ties broken otherwise than by the lowest index"),
    "explored-flag": ("local-q", 2000, "kind:action"),
    "command-arbitration": ("local-q", 2000, "kind:action"),
    "truncation-terminal": ("local-q", 2000, "a truncation treated as terminal"),
}


def test_the_catalogue_covers_every_mutant():
    assert sorted(CATALOGUE) == sorted(L.MUTANTS) and len(L.MUTANTS) >= 15


@pytest.mark.parametrize("bug", sorted(CATALOGUE))
def test_each_mutant_is_caught_by_the_trace_with_its_cause(bug):
    method, steps, expect = CATALOGUE[bug]
    world = RING if bug == "eps-per-step" else None
    model = RING_MODEL if world else MODEL
    r = qdecomp.check_trace(model, traced(method, steps, bug=bug, world=world).text(),
                            keep_going=True)
    assert not r["passed"]
    if expect.startswith("kind:"):
        assert expect[5:] in r["kinds"], r["report"]
    else:
        assert expect in r["causes"], r["report"]
    # the in-process checker stops at the first mismatch
    with pytest.raises(qdecomp.TraceMismatch):
        c = traced(method, steps, bug=bug, writer=qdecomp.TraceChecker, world=world)
        c.finish()


def tables(method, bug=None, runs=10, steps=20000):
    return np.stack([L.run(method, steps, 100 + k, bug=bug)[0] for k in range(runs)])


def test_the_table_routes_name_the_target_and_swapped_components():
    good = qdecomp.check(MODEL, tables("local-q"), "selfish", alpha=1e-6, allowance=0.05)
    assert good["closer_to"] == "Q~_j" and good["permutation"] == []
    bad = qdecomp.check(MODEL, tables("local-q", "sarsa-target"), "selfish", alpha=1e-6,
                        allowance=0.05)
    assert not bad["passed"] and bad["closer_to"] == "Q*_j"
    swapped = qdecomp.check(MODEL, tables("local-q", "swapped"), "selfish", alpha=1e-6,
                            allowance=0.05)
    assert not swapped["passed"] and swapped["permutation"] == [1, 0]


def test_the_users_example_judges_in_three_routes():
    """examples/judge_my_learner.py (about 20 lines of a user's own code): the correct learner
    passes the trace, the tables and the finite-time check; the Sarsa-target mutant fails all
    three, and the trace and the tables name the bug."""
    import subprocess
    import sys
    script = os.path.join(ROOT, "examples", "judge_my_learner.py")
    env = dict(os.environ)
    good = subprocess.run([sys.executable, script], capture_output=True, text=True, env=env)
    assert good.returncode == 0, good.stderr
    lines = good.stdout.splitlines()
    assert lines[0].startswith("trace: replayed 2000 steps (local-q, double): every transition")
    assert any(x.startswith("tables: PASS") and "closer to Q~_j" in x for x in lines)
    assert any(x.startswith("finite: PASS") for x in lines)
    bad = subprocess.run([sys.executable, script, "sarsa-target"], capture_output=True,
                         text=True, env=env)
    assert bad.returncode == 0, bad.stderr
    assert "Sarsa's target in a Q-learner" in bad.stdout
    assert "tables: FAIL" in bad.stdout and "closer to Q*_j" in bad.stdout
    assert "finite: FAIL" in bad.stdout


def test_the_numpy_learner_replays_bit_for_bit():
    """The numpy learner forms x + alpha ((r + gamma next) - x) as the docs write it, so its
    double trace passes the bitwise check; a learner that forms (1 - alpha) x + alpha y does not
    (its values agree within the tolerance, not bit for bit)."""
    for method in ("local-q", "local-sarsa", "global-q", "global-sarsa"):
        r = qdecomp.check_trace(MODEL, traced(method).text(), bitwise=True)
        assert r["passed"], r["report"]
    w = traced("local-q")
    lines = w.text().splitlines()
    for i in range(2, len(lines)):
        f = lines[i].split(" ")
        before, alpha = float(f[8]), float(f[12])
        after = float(f[9])
        y = (after - before) / alpha + before if alpha != 0 else before
        other = (1 - alpha) * before + alpha * y
        if other != after:
            f[9] = repr(other)
            lines[i] = " ".join(f)
            break
    text = "\n".join(lines) + "\n"
    assert qdecomp.check_trace(MODEL, text)["passed"]
    r = qdecomp.check_trace(MODEL, text, bitwise=True)
    assert not r["passed"] and r["field"] == "q0_after"
