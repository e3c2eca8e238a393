"""A property of the array path (issue 25: "a property over from_arrays/from_gym inputs against
the .qdm reader's verdict"): for seeded random arrays, valid or spoiled in one of the ways a user
spoils them (a row that misses 1, a negative or NaN entry, a probability above 1, an infinite
reward), qdecomp.from_arrays and the .qdm reader, given the same numbers as text, agree on the
verdict (both accept or both refuse), and when they accept, on the exact references; from_gym on
the same numbers agrees too. 300 cases from fixed seeds (deterministic)."""

import os

import numpy as np
import pytest

import qdecomp

SPOILS = ["none", "row-sum", "negative", "nan-reward", "above-one", "inf-reward"]


def random_case(seed):
    rng = np.random.default_rng(seed)
    S, A, K = int(rng.integers(1, 5)), int(rng.integers(1, 3)), int(rng.integers(1, 3))
    terminal = np.zeros(S, dtype=bool)
    if S > 1 and rng.random() < 0.5:
        terminal[S - 1] = True
    P = np.zeros((A, S, S))
    R = np.zeros((S, A, S, K))
    for s in range(S):
        if terminal[s]:
            continue
        for a in range(A):
            if A > 1 and a == A - 1 and rng.random() < 0.3:
                continue  # unavailable
            nxt = rng.choice(S, size=int(rng.integers(1, min(S, 8) + 1)), replace=False)
            # k/8 with positive k summing to 8: exact decimals that sum to exactly 1
            cuts = np.sort(rng.choice(np.arange(1, 8), size=len(nxt) - 1, replace=False))
            k = np.diff(np.concatenate([[0], cuts, [8]]))
            P[a, s, nxt] = k / 8
            R[s, a, nxt] = rng.integers(-4, 5, size=(len(nxt), K)) / 4
        if not any(P[a, s].any() for a in range(A)):
            P[0, s, s] = 1.0  # every non-terminal state keeps an action
    spoil = SPOILS[seed % len(SPOILS)]
    live = [(a, s, t) for a in range(A) for s in range(S) for t in range(S) if P[a, s, t] > 0]
    a, s, t = live[int(rng.integers(len(live)))]
    if spoil == "row-sum":
        P[a, s, t] += 1 / 16
    elif spoil == "negative":
        P[a, s, t] = -P[a, s, t]
    elif spoil == "above-one":
        P[a, s, t] = 1.5
    elif spoil == "nan-reward":
        R[s, a, t, 0] = np.nan
    elif spoil == "inf-reward":
        R[s, a, t, 0] = np.inf
    return S, A, K, P, R, terminal, spoil


def qdm_text(S, A, K, P, R, terminal, gamma="9/10"):
    lines = ["qdecomp-model 1", f"gamma {gamma}", f"states {S}", f"actions {A}",
             "components " + str(K) + "".join(f" c{j}" for j in range(K))]
    if terminal.any():
        lines.append("terminal " + " ".join(str(s) for s in np.flatnonzero(terminal)))
    for s in range(S):
        if terminal[s]:
            continue
        for a in range(A):
            if not P[a, s].any():
                lines.append(f"unavailable {s} {a}")
                continue
            for t in range(S):
                if P[a, s, t] != 0:
                    lines.append(f"t {s} {a} {t} {P[a, s, t]!r} " +
                                 " ".join(repr(float(x)) for x in R[s, a, t]))
    return "\n".join(lines) + "\n"


def verdict(build):
    try:
        return build(), None
    except qdecomp.InputError as e:
        return None, str(e)


def references(m):
    r = qdecomp.solve(m, "optimal", exact=True)["optimal"]
    return repr(r["q"].tolist())


def test_the_valid_cases_are_accepted():
    """The generator's unspoiled cases are valid models (so that the agreement above covers
    acceptance, not only refusal)."""
    for seed in range(0, 300, len(SPOILS)):
        S, A, K, P, R, terminal, spoil = random_case(seed)
        assert spoil == "none"
        qdecomp.from_arrays(P, R, "9/10", terminal=terminal)


@pytest.mark.parametrize("seed", range(300))
def test_from_arrays_agrees_with_the_model_reader(seed, tmp_path):
    S, A, K, P, R, terminal, spoil = random_case(seed)
    path = tmp_path / "m.qdm"
    path.write_text(qdm_text(S, A, K, P, R, terminal))
    a, a_err = verdict(lambda: qdecomp.from_arrays(P, R, "9/10", terminal=terminal,
                                                   components=[f"c{j}" for j in range(K)]))
    b, b_err = verdict(lambda: qdecomp.read_model(path))
    assert (a is None) == (b is None), f"{spoil}: from_arrays {a_err!r}, .qdm {b_err!r}"
    if spoil != "none":
        assert a is None, f"{spoil} accepted by both"
    if a is not None:
        assert references(a) == references(b)
    # the Gymnasium dictionary of the same numbers (terminal states as terminated=True)
    gym = {s: {} for s in range(S)}
    for s in range(S):
        for act in range(A):
            rows = [(P[act, s, t], t, list(R[s, act, t]), bool(terminal[t]))
                    for t in range(S) if P[act, s, t] != 0 and not terminal[s]]
            if rows:
                gym[s][act] = rows
        if terminal[s]:
            gym[s][0] = [(1.0, s, [0.0] * K, True)]
    g, g_err = verdict(lambda: qdecomp.from_gym(gym, "9/10", num_actions=A))
    if terminal.any() and not any(terminal[t] for a_ in range(A) for s_ in range(S)
                                  for t in range(S) if P[a_, s_, t] != 0):
        return  # an unreached terminal state is not terminal for from_gym: another model
    assert (g is None) == (a is None), f"{spoil}: from_gym {g_err!r}, from_arrays {a_err!r}"
    if g is not None:
        assert references(g) == references(a)
