"""qdecomp: exact and certified reference values of MDPs with decomposed rewards.

Q-decomposition (Russell & Zimdars, ICML 2003): the reward is a sum of components r_j; local
Sarsa converges to Q*_j (component j's value under the optimal policy), local Q-learning to the
selfish fixed point Q~_j. This module builds models from numpy arrays, the Gymnasium toy-text
dictionary or .qdm files, and returns those references with their certificates.
Guide: docs/python.md.

Numbers are exact: a float is read as its shortest round-trip decimal (0.1 means 1/10), an int
or fractions.Fraction as itself, a str by the model file's grammar ("1/3"). Every (s, a) row of
probabilities must then sum to exactly 1; a row that does not is refused (qdecomp.InputError,
a ValueError) unless snap=True, which moves the difference (at most snap_tolerance) onto the
row's largest probability and says so in model.conversion_report.
"""

from fractions import Fraction
import numbers
import os

import numpy as np

from ._qdecomp import InputError, Model
from ._qdecomp import read_model as _read_model
from ._qdecomp import solve as _solve
from ._qdecomp import _build
from ._qdecomp import check as _check
from ._qdecomp import check_finite as _check_finite
from ._qdecomp import check_trace as _check_trace
from ._qdecomp import _TraceChecker, _describe_schedule
from ._qdecomp import _td_fixed_point

__all__ = ["InputError", "Model", "read_model", "from_arrays", "from_gym", "solve", "check",
           "to_arrays", "to_gym", "save_npz", "load_npz", "check_trace", "save_gym_json",
           "load_gym_json", "convert", "check_finite", "TraceWriter", "TraceChecker",
           "TraceMismatch", "td_fixed_point"]


def _path(path, what="path"):
    """A file path: str or os.PathLike, without NUL (which the system would cut the name at)."""
    p = os.fspath(path)
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    if "\0" in p:
        raise InputError(f"{what}: {p!r} holds a NUL character, which no file name can")
    return p


def read_model(path, format=None, gamma=None, snap=False, snap_tolerance=1e-9):
    """Reads a model exactly: .qdm, Storm's .drn or PRISM's .tra (by the extension or
    `format`: "qdm", "drn" or "prism"); `gamma` (exact text or number) is required for DRN and
    PRISM files without qdecomp's gamma comment. `path` is a str or os.PathLike."""
    return _read_model(_path(path), format=format,
                       gamma=None if gamma is None else _exact_text(gamma, "gamma"),
                       snap=_flag(snap, "snap"),
                       snap_tolerance=_positive_tolerance(snap_tolerance, "snap_tolerance"))


def _exact_text(v, what):
    """The exact text of one number (the model file's grammar)."""
    if isinstance(v, (bool, np.bool_)):
        raise InputError(f"{what}: {v!r} is a bool, not a number")
    if isinstance(v, Fraction):
        return f"{v.numerator}/{v.denominator}"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        f = float(v)
        if not np.isfinite(f):
            raise InputError(f"{what}: {f!r} (every number must be finite)")
        return repr(f)  # the shortest round-trip decimal
    if isinstance(v, str):
        return v
    raise InputError(f"{what}: {v!r} is not a number (float, int, Fraction or str)")


def _flag(v, what):
    """A bool (Python or numpy) and nothing else: "False", 2 or None are not flags."""
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    raise InputError(f"{what}: {v!r} is not a bool (True or False)")


def _index(v, what, n):
    """An integer index in [0, n): an int or numpy integer, never a bool or a float."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral) \
            or not 0 <= int(v) < n:
        raise InputError(f"{what}: {v!r} is not an index in [0, {n})")
    return int(v)


def _actions(policy):
    """One action per state: integers (-1 at terminal states), never bools or floats (1.9)."""
    out = []
    for i, x in enumerate(np.asarray(policy).reshape(-1).tolist()):
        if isinstance(x, bool) or not isinstance(x, numbers.Integral) or x < -1:
            raise InputError(f"policy[{i}]: {x!r} is not an action index (or -1 at a terminal "
                             "state)")
        out.append(int(x))
    return out


def _key(k, what):
    """A dictionary key naming a state or action: an int (not a bool), or a str of ASCII
    digits ("0", "12"; not "1_0", " 1" or other scripts' digits, which int() would take)."""
    if isinstance(k, (bool, np.bool_)):
        raise InputError(f"{what}: key {k!r} is a bool, not an index")
    if isinstance(k, numbers.Integral):
        return int(k)
    if isinstance(k, str) and k.isascii() and k.isdigit():
        return int(k)
    raise InputError(f"{what}: key {k!r} is not an index (an int, or a string of digits 0-9)")


def _positive_tolerance(v, what):
    f = float(v)
    if not (f >= 0) or not np.isfinite(f):
        raise InputError(f"{what}: {v!r} must be finite and >= 0")
    return f


def _numbers(values, what):
    """A flat float64 array (each read as its shortest decimal) or a list of exact texts."""
    a = np.asarray(values)
    if a.dtype.kind == "f":
        return np.ascontiguousarray(a, dtype=np.float64).reshape(-1)
    if a.dtype.kind in "iu":
        if a.size == 0 or np.max(np.abs(a.astype(np.float64))) < 2.0**53:
            return np.ascontiguousarray(a, dtype=np.float64).reshape(-1)
        return [str(int(x)) for x in a.reshape(-1)]
    if a.dtype == object:
        return [_exact_text(x, f"{what}[{i}]") for i, x in enumerate(a.reshape(-1))]
    raise InputError(f"{what}: arrays of dtype {a.dtype} are not numbers")


def _gamma_text(gamma):
    return _exact_text(gamma, "gamma")


def _terminal_flags(terminal, S):
    if terminal is None:
        return None
    t = np.asarray(terminal)
    if t.dtype == bool:
        if t.shape != (S,):
            raise InputError(f"terminal: shape {t.shape}, expected ({S},) flags or a list of states")
        return [bool(x) for x in t]
    if t.ndim == 1 and S > 1 and t.size == S and t.dtype.kind in "iu" and \
            set(np.unique(t).tolist()) <= {0, 1}:
        raise InputError(f"terminal: {S} integers 0/1 could be flags or state indices; give "
                         "flags as booleans (dtype bool) or the terminal states as a list of "
                         "indices of another length")
    flags = [False] * S
    for i, s in enumerate(t.reshape(-1).tolist() if t.dtype.kind in "iu" else t.reshape(-1)):
        flags[_index(s, f"terminal[{i}]", S)] = True
    return flags


def _component_names(components, K):
    if components is None:
        return [f"c{j}" for j in range(K)]
    components = [str(c) for c in components]
    if len(components) != K:
        raise InputError(f"components: {len(components)} names for {K} reward components")
    return components


def from_arrays(P, R, gamma, *, components=None, terminal=None, actions=None, states=None,
                name="", snap=False, snap_tolerance=1e-9):
    """A model from arrays.

    P: transition probabilities, either an array of shape (A, S, S) with P[a, s, s'], or a list
       of A CSR triples (data, indices, indptr) of S x S matrices (duplicates are summed).
    R: rewards, shape (S, A, K) (paid on every transition of (s, a)) or (S, A, S, K) (paid on
       the transition s -> s'); K is the number of components. With CSR triples, R may also be
       a list of A arrays of shape (nnz_a, K) aligned with each triple's data (per transition).
    gamma: discount in (0, 1] (float, Fraction or str).
    terminal: S booleans, or a list of terminal states (absorbing, value 0; rows leaving them
       are ignored and counted in conversion_report).
    actions, states: names (optional); components: K names (default c0..c{K-1}).
    An action whose row is all zero at a non-terminal state is unavailable there.
    """
    csr = isinstance(P, (list, tuple)) and len(P) > 0 and isinstance(P[0], (list, tuple)) \
        and len(P[0]) == 3
    per_entry = csr and isinstance(R, (list, tuple))
    if per_entry:
        # rewards aligned with the CSR data: R[a] of shape (nnz_a, K)
        if len(R) != len(P):
            raise InputError(f"R: {len(R)} reward arrays for {len(P)} actions")
        R = [np.asarray(x) for x in R]
        for a, x in enumerate(R):
            if x.ndim != 2 or x.shape[0] != np.asarray(P[a][0]).size:
                raise InputError(f"R[{a}]: shape {x.shape}; expected (len(P[{a}] data), K)")
        if len({x.shape[1] for x in R}) != 1:
            raise InputError("R: the arrays give different numbers of components")
    else:
        R = np.asarray(R)
        if R.ndim not in (3, 4):
            raise InputError(f"R: {R.ndim} dimensions; expected (S, A, K) or (S, A, S, K)")
    if csr:
        A = len(P)
        if per_entry:
            S = np.asarray(P[0][2]).size - 1
        else:
            S = R.shape[0]
        ss, aa, nn, pp = [], [], [], []
        for a, (data, indices, indptr) in enumerate(P):
            indptr = np.asarray(indptr, dtype=np.int64)
            indices = np.asarray(indices, dtype=np.int64)
            data = np.asarray(data)
            if indptr.shape != (S + 1,) or indices.shape != data.shape or \
                    (indptr.size and (indptr[0] != 0 or indptr[-1] != data.size
                                      or np.any(np.diff(indptr) < 0))):
                raise InputError(f"P[{a}]: not a CSR triple of an {S} x {S} matrix "
                                 f"(indptr of length {S + 1}, increasing, ending at len(data))")
            ss.append(np.repeat(np.arange(S, dtype=np.int64), np.diff(indptr)))
            aa.append(np.full(data.size, a, dtype=np.int64))
            nn.append(indices)
            pp.append(data.reshape(-1))
        s = np.concatenate(ss) if ss else np.zeros(0, np.int64)
        a_idx = np.concatenate(aa) if aa else np.zeros(0, np.int64)
        nxt = np.concatenate(nn) if nn else np.zeros(0, np.int64)
        prob = np.concatenate(pp) if pp else np.zeros(0)
        keep = prob != 0
        s, a_idx, nxt, prob = s[keep], a_idx[keep], nxt[keep], prob[keep]
        if per_entry:
            entry_rewards = np.concatenate(R)[keep]
    else:
        P = np.asarray(P)
        if P.ndim != 3 or P.shape[1] != P.shape[2]:
            raise InputError(f"P: shape {P.shape}; expected (A, S, S) or a list of CSR triples")
        A, S = P.shape[0], P.shape[1]
        if P.dtype == object or P.dtype.kind not in "iuf":
            for i, x in enumerate(P.reshape(-1)):
                _exact_text(x, f"P[flat index {i}]")  # None, str or bool is not a number
            if P.dtype.kind not in "iufO":
                raise InputError(f"P: arrays of dtype {P.dtype} are not numbers")
        a_idx, s, nxt = (np.asarray(x, dtype=np.int64) for x in np.nonzero(P))
        prob = P[a_idx, s, nxt]
    if np.any((nxt < 0) | (nxt >= S)):
        raise InputError(f"P: a next-state index is outside [0, {S})")
    if per_entry:
        rewards = entry_rewards
        K = rewards.shape[1]
    else:
        if R.shape[0] != S or R.shape[1] != A or (R.ndim == 4 and R.shape[2] != S):
            want = f"({S}, {A}, K)" if R.ndim == 3 else f"({S}, {A}, {S}, K)"
            raise InputError(f"R: shape {R.shape}; expected {want} for {S} states and {A} "
                             "actions")
        K = R.shape[-1]
        rewards = R[s, a_idx] if R.ndim == 3 else R[s, a_idx, nxt]
    return _build(S, A, _component_names(components, K), _gamma_text(gamma), s, a_idx, nxt,
                  _numbers(prob, "P"), _numbers(rewards, "R"), _terminal_flags(terminal, S),
                  name, [str(x) for x in states] if states is not None else [],
                  [str(x) for x in actions] if actions is not None else [],
                  _flag(snap, "snap"), _positive_tolerance(snap_tolerance, "snap_tolerance"))


def from_gym(P, gamma, *, components=None, num_actions=None, name="", actions=None,
             states=None, snap=False, snap_tolerance=1e-9):
    """A model from the Gymnasium toy-text dictionary P[s][a] = [(prob, next, reward,
    terminated), ...] (also with string keys, as loaded from JSON).

    reward is a number (one component) or a sequence of K numbers. A next state reached with
    terminated=True is terminal (absorbing, value 0): its own rows are ignored (counted in
    conversion_report); a state reached both with terminated True and False is refused.
    Duplicate next states are merged (probabilities summed, rewards probability-weighted).
    """
    def items(d, what):
        if isinstance(d, dict):
            out, seen = [], {}
            for k, v in d.items():
                i = _key(k, what)
                if i in seen:
                    raise InputError(f"{what}: keys {seen[i]!r} and {k!r} name the same index {i}")
                seen[i] = k
                out.append((i, v))
            return out
        return list(enumerate(d))

    rows = items(P, "P")
    S = len(rows)
    seen = sorted(k for k, _ in rows)
    if seen != list(range(S)):
        raise InputError(f"P: the states must be 0..{S - 1}")
    A = num_actions or 0
    ss, aa, nn, pp, rr = [], [], [], [], []
    reached_terminal = {}
    K = None
    for s, by_action in rows:
        for a, entries in items(by_action, f"P[{s}]"):
            if a < 0 or (num_actions is not None and a >= num_actions):
                raise InputError(f"P[{s}][{a}]: action out of range")
            A = max(A, a + 1)
            for i, e in enumerate(entries):
                where = f"P[{s}][{a}][{i}]"
                if len(e) != 4:
                    raise InputError(f"{where}: expected (prob, next_state, reward, terminated)")
                p, nxt, r, done = e
                nxt = _index(nxt, f"{where}: next state", S)
                r = list(r) if isinstance(r, (list, tuple, np.ndarray)) else [r]
                if K is None:
                    K = len(r)
                elif len(r) != K:
                    raise InputError(f"{where}: {len(r)} reward components, earlier entries had {K}")
                done = _flag(done, f"{where}: terminated")
                if reached_terminal.setdefault(nxt, done) != done:
                    raise InputError(f"{where}: state {nxt} is reached both with terminated="
                                     f"{not done} and terminated={done}")
                ss.append(s)
                aa.append(a)
                nn.append(nxt)
                pp.append(_exact_text(p, f"{where} probability"))
                rr.extend(_exact_text(x, f"{where} reward") for x in r)
    if K is None:
        raise InputError("P: no transitions")
    terminal = [bool(reached_terminal.get(s, False)) for s in range(S)]
    if actions is not None:
        A = max(A, len(actions))
    return _build(S, A, _component_names(components, K), _gamma_text(gamma),
                  np.asarray(ss, dtype=np.int64), np.asarray(aa, dtype=np.int64),
                  np.asarray(nn, dtype=np.int64), pp, rr, terminal, name,
                  [str(x) for x in states] if states is not None else [],
                  [str(x) for x in actions] if actions is not None else [],
                  _flag(snap, "snap"), _positive_tolerance(snap_tolerance, "snap_tolerance"))


def solve(model, what="all", *, exact=False, tolerance=1e-9, method="pi", policy=None):
    """Reference values of `model`.

    what: "optimal" (Q*, V*, pi* and Q*_j, V*_j), "selfish" (Q~_j, pi~, and the true values
    Q_j^pi~, V_j^pi~ and the loss V* - V^pi~), "evaluate" (Q_j^pi of `policy`: one action per
    state, or an S x A matrix pi(a|s) whose rows, read as shortest decimals, sum to exactly 1),
    or "all" (optimal and selfish, and evaluate when a policy is given).
    exact: rational arithmetic (small models); values are fractions.Fraction in object arrays.
    tolerance: the certified bound requested (double mode); method: "pi" or "vi".
    Returns a dict of dicts of numpy arrays (q[j, s, a], v[j, s]; NaN or None where an action is
    unavailable) with a "certificate" dict each (status, accuracy, bound, ...). The GIL is
    released while solving.
    """
    matrix = None
    if policy is not None:
        if what not in ("evaluate", "all"):
            raise InputError(f"policy: given with what={what!r}, which does not use it "
                             "(what='evaluate' or 'all')")
        p = np.asarray(policy)
        if p.ndim == 2:  # pi(a|s), S x A
            matrix = np.asarray(p, dtype=np.float64).tolist()
            policy = None
        else:
            policy = _actions(p)
    return _solve(model, what, _flag(exact, "exact"), float(tolerance), method, policy, matrix)


def td_fixed_point(model, features, *, policy="pi*", epsilon=0, weighting="visits",
                   start_states=None):
    """The exact limit of linear Sarsa(0) evaluation (docs/cli.md, "td-fixed-point").

    features: a feature file (.qdf, docs/formats.md) or an array phi[s, a, f] of shape
    (S, A, F) (entries of terminal states and unavailable actions are ignored; each double is
    taken exactly). policy: "pi*", "pi~" or one action per state (-1 at terminal states);
    epsilon: evaluate (1 - epsilon) pi + epsilon uniform (exact, in [0, 1]); weighting:
    "visits" (expected visits per episode from a uniform start state) or "discounted";
    start_states: indices (default every non-terminal state).
    Returns a dict: status, accuracy, message, weighting and, when the fixed point exists,
    theta[j, f] (theta_text: exact), projection_weights[j, f], td_bias, floor_q_pi,
    floor_q_star and floor_q_tilde (each {"rms": [K], "max": [K]} or None), pair_weight[s, a],
    q_pi[j, s, a] and q_td[j, s, a] (NaN off the model's pairs). Exact rational arithmetic.
    """
    path = flat = None
    F = 0
    if isinstance(features, (str, os.PathLike)):
        path = _path(features, "features")
    else:
        a = np.asarray(features, dtype=np.float64)
        if a.ndim != 3:
            raise InputError(f"features: an array of shape (S, A, F), not {a.shape}")
        F = int(a.shape[2])
        flat = a.reshape(-1).tolist()
    name = actions = None
    if isinstance(policy, str):
        name = policy
    else:
        actions = _actions(policy)
    starts = [] if start_states is None else [_index(s, "start_states", model.num_states)
                                              for s in start_states]
    return _td_fixed_point(model, path, flat, F, name, actions, _exact_text(epsilon, "epsilon"),
                           str(weighting), starts)


def _count(v, what):
    """An integer argument: an int (or numpy integer), never a bool or a float such as 2.9."""
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Integral):
        raise InputError(f"{what}: {v!r} is not an integer")
    return int(v)


def check(model, tables, against="selfish", *, visits=None, alpha=1e-3, allowance=0.0,
          tolerance=-1.0, min_visits=1, min_runs=2, policy=None, method="pi",
          solver_tolerance=1e-9, partial=False):
    """Verdicts on learned tables (docs/oracle.md; the same as `qdecomp check`).

    tables: shape (runs, K, S, A) (several independent runs, e.g. seeds) or (K, S, A) (one
    run), Q_j(s, a) as learned; NaN where a run has no value. visits: the same shape (optional);
    a run's value is used only where visits >= min_visits.
    against: "selfish" (Q~_j, local Q's limit), "optimal" (Q*_j, local Sarsa's) or "policy"
    (Q_j^pi of `policy`, one action per state).
    Many runs: each entry passes when the reference lies in its Bonferroni t-interval
    (family-wise false-failure probability alpha under a normal model of the runs) widened by
    `allowance` and the reference's certified bound. One run: within `tolerance` (-1: 1e-2
    max(1, max |reference|)). Entries with too few usable runs are "unvisited", not judged:
    then the verdict is "INCOMPLETE" (passed False) unless partial=True ("PASS (partial)");
    with no judged entry it is "NOTHING JUDGED", never a pass.
    Returns a dict: passed, verdict, not_judged (None, or the line saying what was not judged),
    counts, statement, closer_to ("Q~_j" or "Q*_j": which limit the
    means are nearer), per-entry arrays (K, S, A) mean, allowed, reference_values,
    other_values, status, the greedy policy beside pi_star and pi_tilde, and failures (text).
    The references (solved by `method`, "pi" or "vi", to `solver_tolerance`) are kept in the
    model, so that checking more tables of the same model does not solve again.
    """
    if policy is not None:
        policy = _actions(policy)
    t = np.ascontiguousarray(np.asarray(tables, dtype=np.float64))
    v = None if visits is None else np.ascontiguousarray(np.asarray(visits, dtype=np.float64))
    return _check(model, t, v, against, float(alpha), float(allowance), float(tolerance),
                  float(min_visits), _count(min_runs, "min_runs"), policy, method,
                  float(solver_tolerance), bool(partial))


def to_arrays(model, exact=False, dense=False):
    """The model as arrays: P as A CSR triples (data, indices, indptr) of S x S matrices, R as
    A arrays of shape (nnz_a, K) aligned with them (per transition), and gamma, terminal,
    names; `from_arrays(**to_arrays(m, exact=True))` gives the same model. dense=True: P of
    shape (A, S, S) and R of shape (S, A, S, K), the layout of from_arrays' examples (zeros
    where there is no transition; for small models). exact=False: float64 (the nearest
    doubles), which read back as their shortest decimals: the same model when its numbers are
    short decimals, otherwise from_arrays refuses the rows (or snaps them with snap=True: then
    a model within the snap tolerance).
    """
    t = model._transitions(exact)
    S, A = model.num_states, model.num_actions
    s, a, nxt = t["s"], t["a"], t["next"]
    if _flag(dense, "dense"):
        K = model.num_components
        dtype = object if exact else np.float64
        Pd = np.zeros((A, S, S), dtype=dtype)
        Rd = np.zeros((S, A, S, K), dtype=dtype)
        if exact:
            Pd[...] = Fraction(0)
            Rd[...] = Fraction(0)
        for i in range(len(s)):
            Pd[a[i], s[i], nxt[i]] = Fraction(t["p"][i]) if exact else t["p"][i]
            for j in range(K):
                x = t["r"][i][j]
                Rd[s[i], a[i], nxt[i], j] = Fraction(x) if exact else x
        return dict(P=Pd, R=Rd, gamma=model.gamma, terminal=np.asarray(model.terminal),
                    components=model.components, actions=model.actions,
                    states=_state_names(model), name=model.name)
    if exact:
        p = np.array([Fraction(x) for x in t["p"]], dtype=object)
        r = np.array([[Fraction(x) for x in row] for row in t["r"]], dtype=object).reshape(
            len(t["r"]), model.num_components)
    else:
        p, r = t["p"], t["r"]
    P, R = [], []
    for act in range(A):
        m = a == act
        indptr = np.concatenate([[0], np.cumsum(np.bincount(s[m], minlength=S))]).astype(np.int64)
        P.append((p[m], nxt[m], indptr))
        R.append(r[m])
    return dict(P=P, R=R, gamma=model.gamma, terminal=np.asarray(model.terminal),
                components=model.components, actions=model.actions,
                states=_state_names(model), name=model.name)


def _state_names(model):
    """The model's state names, or None when it has none (its labels are then the indices)."""
    labels = model.states
    return None if labels == [str(i) for i in range(len(labels))] else labels


def to_gym(model, exact=False):
    """The Gymnasium toy-text dictionary P[s][a] = [(prob, next_state, rewards, terminated)]
    (rewards a tuple of K numbers; terminal states get a self-loop of probability 1 and reward
    0, marked terminated, as toy-text environments do; unavailable actions are left out).
    `from_gym(to_gym(m), m.gamma)` gives the same model."""
    t = model._transitions(exact)
    conv = (lambda x: Fraction(x)) if exact else float
    terminal = list(model.terminal)
    K = model.num_components
    P = {s: {} for s in range(model.num_states)}
    for i in range(len(t["s"])):
        s, a, n = int(t["s"][i]), int(t["a"][i]), int(t["next"][i])
        rew = tuple(conv(x) for x in (t["r"][i] if exact else t["r"][i].tolist()))
        P[s].setdefault(a, []).append((conv(t["p"][i]), n, rew, bool(terminal[n])))
    for s in range(model.num_states):
        if terminal[s]:
            P[s] = {0: [(1 if exact else 1.0, s, tuple([0] * K), True)]}
    return P


def save_npz(model, path):
    """The model as a numpy .npz (np.savez, uncompressed): arrays s, a, next (int64), p and r
    (float64, r of shape (n, K); the double model), p_exact and r_exact (the exact numbers as
    text, so that nothing is lost), terminal (bool), and gamma, components, actions, states,
    name as text arrays. load_npz reads it back exactly."""
    t = model._transitions(False)
    e = model._transitions(True)
    arrays = dict(s=t["s"], a=t["a"], next=t["next"], p=t["p"], r=t["r"],
                  p_exact=np.array(e["p"], dtype=str),
                  r_exact=np.array(e["r"], dtype=str).reshape(len(e["r"]), model.num_components),
                  terminal=np.asarray(model.terminal), gamma=np.array(str(model.gamma)),
                  components=np.array(model.components, dtype=str),
                  actions=np.array(model.actions, dtype=str),
                  states=np.array(_state_names(model) or [], dtype=str),
                  name=np.array(model.name), num_states=np.array(model.num_states),
                  num_actions=np.array(model.num_actions))
    path = str(path)
    if not path.endswith(".npz"):
        path += ".npz"  # as np.savez does
    _write_atomically(path, lambda f: np.savez(f, **arrays), binary=True)


def _write_atomically(path, write, binary=False):
    """write(file object) into a temporary file beside `path`, fsync'ed, then renamed over it:
    a reader never sees a half-written file (the CLI's rule, src/mdp/atomic_file.hpp)."""
    import os
    import tempfile
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=d, prefix="." + os.path.basename(path) + ".tmp.")
    try:
        with os.fdopen(fd, "wb" if binary else "w") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def load_npz(path):
    """A model from save_npz's file (the exact numbers if present, else the floats)."""
    import zipfile
    try:
        z = np.load(_path(path), allow_pickle=False)
        z.files  # noqa: B018 (np.load is lazy for .npz; a bad zip shows here or on reading)
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as e:
        raise InputError(f"{path}: not a qdecomp .npz file ({e})") from None
    need = ["s", "a", "next", "p", "r", "terminal", "gamma", "components", "num_states",
            "num_actions"]
    for k in need:
        if k not in z.files:
            raise InputError(f"{path}: no array '{k}' (expected the layout of qdecomp.save_npz)")
    sizes = {}
    for k in ("num_states", "num_actions"):
        v = z[k]
        if v.ndim != 0 or v.dtype.kind not in "iu" or not 1 <= int(v) < 2**31:
            raise InputError(f"{path}: {k} {v!r} is not a count in [1, 2^31)")
        sizes[k] = int(v)
    S, A = sizes["num_states"], sizes["num_actions"]
    comps = [str(c) for c in z["components"]]
    exact = "p_exact" in z.files and "r_exact" in z.files
    p = [str(x) for x in z["p_exact"]] if exact else z["p"]
    r = [str(x) for x in z["r_exact"].reshape(-1)] if exact else z["r"].reshape(-1)
    names = lambda k: [str(x) for x in z[k]] if k in z.files else []
    return _build(S, A, comps, str(z["gamma"]), np.asarray(z["s"], dtype=np.int64),
                  np.asarray(z["a"], dtype=np.int64), np.asarray(z["next"], dtype=np.int64), p,
                  r, [bool(x) for x in z["terminal"]], str(z["name"]) if "name" in z.files else "",
                  names("states"), names("actions"), False, 1e-9)


def check_trace(model, trace, *, tolerance=1e-9, keep_going=False, bitwise=False):
    """Replays a learner trace (docs/trace-format.md; `trace` is its text, or a path) in exact
    rationals, as `qdecomp check-trace`: a dict with passed, steps, and for the first mismatch
    step, line, field, got, expected, why and a one-line message; with keep_going=True every
    mismatch is counted: mismatches, kinds {kind: count}, causes {likely bug: count}, examples
    (the first three of each kind, as dicts) and report (the lines check-trace prints).
    bitwise=True: a double trace's values must be the IEEE doubles of the documented update
    x + alpha ((r + gamma next) - x), bit for bit (docs/trace-format.md)."""
    if isinstance(trace, os.PathLike) or (isinstance(trace, str) and "\n" not in trace
                                          and not trace.startswith("qdecomp-trace")):
        try:
            with open(os.fspath(trace), encoding="utf-8", newline="") as f:
                trace = f.read()
        except OSError as e:
            raise InputError(f"{trace}: cannot open the trace ({e.strerror}); pass the trace's "
                             "text (which holds a line end) or an existing path") from None
    if not isinstance(trace, str):
        raise InputError(f"trace: {type(trace).__name__} is neither a trace's text nor a path")
    return _check_trace(model, trace, float(tolerance), _flag(keep_going, "keep_going"),
                        _flag(bitwise, "bitwise"))


_METHODS = ("local-q", "local-sarsa", "global-q", "global-sarsa")


class TraceMismatch(AssertionError):
    """A step of your learner differs from the method's (TraceChecker). `result` is the
    check-trace verdict (a dict, as check_trace returns); str() is its message."""

    def __init__(self, result):
        super().__init__(result["message"])
        self.result = result


class TraceWriter:
    """Writes your learner's run as a golden trace (docs/trace-format.md), one `step(...)` per
    transition, for `qdecomp check-trace` or check_trace():

        w = qdecomp.TraceWriter(model, "local-q", step_size="visit-count:1:0.7",
                                exploration="glie:100", initial_q=1)
        ... w.step(s, a, r, s2, a2, q_before, q_after, alpha, explored, terminal, truncated)
        w.save("my.trace")    # or check_trace(model, w.text())

    method: local-q, local-sarsa, global-q or global-sarsa; step_size and exploration in the
    schedule grammar (docs/learners.md: "visit-count:1:0.7", "constant:1/2", "glie:100", ...);
    arithmetic "double" (numbers written as Python's shortest repr) or "exact" (Fractions or
    ints, written p/q). r: the K rewards of the transition (the model's components, for global
    learners too); q_before and q_after: each table's Q(s, a) before and after the update (K
    values for local learners, 1 for global ones); a2: the action chosen at s2, or -1 when none
    is (terminal s2; Q-learning at a truncation; Sarsa at a truncation that does not
    bootstrap). Step and episode numbers are counted for you. ties="any" if your arbitrator
    breaks ties otherwise than by the lowest index."""

    def __init__(self, model, method, *, step_size, exploration, initial_q=0,
                 arithmetic="double", max_episode_steps=0, truncation_bootstraps=True,
                 start_states=None, seed=0, run=0, ties=None, label="model"):
        if method not in _METHODS:
            raise InputError(f"method: {method!r} (one of {', '.join(_METHODS)})")
        if arithmetic not in ("double", "exact"):
            raise InputError(f"arithmetic: {arithmetic!r} (double or exact)")
        if ties not in (None, "lowest-index", "any"):
            raise InputError(f"ties: {ties!r} (lowest-index or any)")
        self.model, self.method, self.exact = model, method, arithmetic == "exact"
        self.K = model.num_components
        self.T = self.K if method.startswith("local") else 1
        exact = self.exact
        self._fmt = self._exact_number if exact else self._double_number
        starts = "default" if not start_states else ",".join(
            str(_index(x, f"start_states[{i}]", model.num_states))
            for i, x in enumerate(start_states))
        fields = [("seed", str(_count(seed, "seed"))), ("run", str(_count(run, "run"))),
                  ("method", method), ("model", str(label)), ("arithmetic", arithmetic),
                  ("states", str(model.num_states)), ("actions", str(model.num_actions)),
                  ("components", str(self.K)), ("tables", str(self.T)),
                  ("gamma", self._fmt(model.gamma if exact else float(model.gamma))),
                  ("step_size", _describe_schedule("step_size", str(step_size), exact)),
                  ("exploration", _describe_schedule("exploration", str(exploration), exact)),
                  ("initial_q", self._fmt(initial_q)),
                  ("max_episode_steps", str(_count(max_episode_steps, "max_episode_steps"))),
                  ("truncation_bootstraps", "1" if _flag(truncation_bootstraps,
                                                          "truncation_bootstraps") else "0"),
                  ("start_states", starts)]
        self._fields = fields
        self._ties = ties
        self._lines = []
        self._step = 0
        self._episode = 0
        cols = ["step", "episode", "s", "a"] + [f"r_{j}" for j in range(self.K)] + ["s'", "a'"]
        for t in range(self.T):
            cols += [f"q{t}_before", f"q{t}_after"]
        self._columns = "# " + " ".join(cols + ["alpha", "explored", "terminal", "truncated"])

    @staticmethod
    def _double_number(x):
        if isinstance(x, (bool, np.bool_)):
            raise InputError(f"{x!r} is a bool, not a number")
        f = float(x)
        if not np.isfinite(f):
            raise InputError(f"{f!r}: trace numbers are finite")
        return repr(f)

    @staticmethod
    def _exact_number(x):
        if isinstance(x, (bool, np.bool_)):
            raise InputError(f"{x!r} is a bool, not a number")
        if isinstance(x, numbers.Integral):
            return str(int(x))
        if isinstance(x, Fraction):
            return str(x.numerator) if x.denominator == 1 else f"{x.numerator}/{x.denominator}"
        if isinstance(x, float):
            raise InputError(f"{x!r}: an exact trace holds Fractions or ints, not floats")
        return _exact_text(x, "number")

    def header(self, steps):
        """The header line (without its line end) for a trace of `steps` steps."""
        fields = self._fields + [("steps", str(steps))]
        if self._ties:
            fields.append(("ties", self._ties))
        return "qdecomp-trace 1\t" + "\t".join(f"{k}={v}" for k, v in fields)

    def line(self, s, a, r, s2, a2, q_before, q_after, alpha, explored, terminal, truncated):
        """The step line of one transition (numbered), and the numbering moved on."""
        r, qb, qa = list(np.ravel(r)), list(np.ravel(q_before)), list(np.ravel(q_after))
        if len(r) != self.K:
            raise InputError(f"step {self._step}: {len(r)} rewards, the model has {self.K}")
        if len(qb) != self.T or len(qa) != self.T:
            raise InputError(f"step {self._step}: {len(qb)} before and {len(qa)} after values, "
                             f"the method has {self.T} table(s)")
        f = self._fmt
        fields = [str(self._step), str(self._episode), str(int(s)), str(int(a))]
        fields += [f(x) for x in r] + [str(int(s2)), str(int(a2))]
        for b, c in zip(qb, qa):
            fields += [f(b), f(c)]
        fields += [f(alpha), "1" if explored else "0", "1" if terminal else "0",
                   "1" if truncated else "0"]
        self._step += 1
        if terminal or truncated:
            self._episode += 1
        return " ".join(fields)

    def step(self, s, a, r, s2, a2, q_before, q_after, alpha, explored, terminal, truncated):
        """Records one transition (arguments as in the class comment)."""
        self._lines.append(self.line(s, a, r, s2, a2, q_before, q_after, alpha, explored,
                                     terminal, truncated))

    def text(self):
        """The whole trace so far, as check-trace reads it."""
        return "\n".join([self.header(len(self._lines)), self._columns] + self._lines) + "\n"

    def save(self, path):
        """Writes text() to `path` atomically."""
        _write_atomically(os.fspath(path), lambda f: f.write(self.text()))


class TraceChecker(TraceWriter):
    """check-trace in process, fed step by step: the same arguments as TraceWriter, and
    `step(...)` raises TraceMismatch at the first step that differs from the method (every
    field checked as check-trace does), so that a learner can be checked while it runs, with no
    file. finish() runs the end checks (the exploration count) and returns the verdict.
    bitwise=True as for check_trace."""

    def __init__(self, model, method, *, tolerance=1e-9, bitwise=False, **kw):
        super().__init__(model, method, **kw)
        self._checker = _TraceChecker(model, self.header(0), float(tolerance), False,
                                      _flag(bitwise, "bitwise"))
        self._checker.feed(self._columns)

    def step(self, s, a, r, s2, a2, q_before, q_after, alpha, explored, terminal, truncated):
        line = self.line(s, a, r, s2, a2, q_before, q_after, alpha, explored, terminal,
                         truncated)
        if not self._checker.feed(line):
            raise TraceMismatch(self._checker.result())

    def finish(self):
        """The verdict after the end checks; raises TraceMismatch if one fails."""
        r = self._checker.finish(self._step)
        if not r["passed"]:
            raise TraceMismatch(r)
        return r


GYM_JSON_FORMAT = "qdecomp-gym-json"


def _json_number(x):
    """An exact Fraction as JSON: a number when its shortest float is exactly it, else "p/q"."""
    f = float(x)
    if Fraction(repr(f)) == x:
        return int(x) if x.denominator == 1 and abs(x) < 2**53 else f
    return f"{x.numerator}/{x.denominator}"


def save_gym_json(model, path):
    """The model as a JSON file holding the Gymnasium toy-text dictionary (to_gym, exact) with
    what the dictionary cannot hold beside it: {"format": "qdecomp-gym-json", "version": 1,
    "gamma", "components", "actions", "states", "name", "P": {s: {a: [[prob, next, [r_1..r_K],
    terminated], ...]}}}. Numbers are JSON numbers when they are doubles exactly (read back as
    their shortest decimals, which are the same rationals), else strings "p/q". Written
    atomically (a temporary file renamed over the target)."""
    import json
    P = to_gym(model, exact=True)
    out = {"format": GYM_JSON_FORMAT, "version": 1, "gamma": _json_number(model.gamma),
           "components": list(model.components), "actions": list(model.actions),
           "states": _state_names(model) or [],  # [] when the states have no names
           "name": model.name,
           "P": {str(s): {str(a): [[_json_number(p), n, [_json_number(x) for x in r], bool(d)]
                                   for (p, n, r, d) in rows]
                          for a, rows in by_a.items()} for s, by_a in P.items()}}
    def dump(f):
        json.dump(out, f)
        f.write("\n")
    _write_atomically(str(path), dump)


def load_gym_json(path, *, gamma=None, snap=False, snap_tolerance=1e-9):
    """A model from save_gym_json's file, or from a bare Gymnasium dictionary in JSON (then
    `gamma` is required, and components are named c0, c1, ...)."""
    import json
    with open(path) as f:
        try:
            j = json.load(f)
        except json.JSONDecodeError as e:
            raise InputError(f"{path}: not JSON ({e})") from None
    if isinstance(j, dict) and j.get("format") == GYM_JSON_FORMAT:
        if j.get("version") != 1:
            raise InputError(f"{path}: {GYM_JSON_FORMAT} version {j.get('version')!r} is not read")
        for k in ("gamma", "P", "components"):
            if k not in j:
                raise InputError(f"{path}: no key '{k}'")
        return from_gym(j["P"], j["gamma"] if gamma is None else gamma,
                        components=j["components"], actions=j.get("actions"),
                        states=j.get("states") or None, name=j.get("name", ""), snap=snap,
                        snap_tolerance=snap_tolerance)
    if gamma is None:
        raise InputError(f"{path}: a bare Gymnasium dictionary holds no discount: give gamma")
    return from_gym(j, gamma, snap=snap, snap_tolerance=snap_tolerance)


def _format_of(path, fmt):
    if fmt is not None:
        return fmt
    for ext, name in ((".qdm", "qdm"), (".drn", "drn"), (".tra", "prism"), (".npz", "npz"),
                      (".json", "json")):
        if str(path).endswith(ext):
            return name
    raise InputError(f"{path}: cannot tell the format from the extension (.qdm, .drn, .tra, "
                     ".npz or .json); name it")


def convert(source, target, *, source_format=None, target_format=None, gamma=None, snap=False,
            snap_tolerance=1e-9, discount_as_sink=False):
    """Converts a model file between .qdm, Storm's .drn, PRISM's .tra (+ .lab, .trew), numpy
    .npz (save_npz) and Gymnasium JSON (save_gym_json), exactly; returns the notes on what the
    target format could not hold (docs/formats.md). `gamma` (exact text or number) is needed
    for files that hold none."""
    src, dst = _format_of(source, source_format), _format_of(target, target_format)
    g = None if gamma is None else _gamma_text(gamma)
    if src == "npz":
        m = load_npz(source)
    elif src == "json":
        m = load_gym_json(source, gamma=g, snap=snap, snap_tolerance=snap_tolerance)
    else:
        m = read_model(str(source), format=src, gamma=g, snap=snap, snap_tolerance=snap_tolerance)
    if dst in ("npz", "json"):
        notes = []
        if discount_as_sink:
            m, notes = m._discount_as_sink()
        (save_npz if dst == "npz" else save_gym_json)(m, str(target))
        return notes
    return m.write(str(target), format=dst, discount_as_sink=discount_as_sink)


def check_finite(model, tables, method, steps, *, step_size="visit-count:1:0.7",
                 exploration="glie:100", initial_q="0", max_episode_steps=0,
                 truncation_terminal=False, start_states=None, visits=None, seeds=30, seed=1,
                 threads=1, alpha=1e-3, min_visits=1, partial=False):
    """Judges a decomposed learner after `steps` steps, before its limit (docs/oracle.md,
    `qdecomp check-finite`): `tables` (runs, K, S, A) of your runs against `seeds` runs of
    qdecomp's own learner with the same settings (the schedules in the CLI's syntax, e.g.
    "constant:1/2", "visit-count:1:0.7", "glie:100"; `start_states` names or indices), entry by
    entry: Welch's two-sample test, Bonferroni over the entries, family-wise false-failure
    probability at most `alpha` when the two laws are the same (and roughly normal per entry).
    Untested entries make the verdict "INCOMPLETE" unless partial=True.
    Returns a dict: passed, verdict, not_judged, counts (pass/fail/untested), statement,
    threshold, and arrays of shape (K, S, A): p, mean_yours, mean_qdecomp, status. The counts
    have the CLI's ranges (steps <= 10^12, seeds <= 10^6, threads <= 1024). The run holds the
    GIL released; it checks for Ctrl-C between blocks of runs."""
    t = np.ascontiguousarray(tables, dtype=np.float64)
    v = None if visits is None else np.ascontiguousarray(visits, dtype=np.float64)
    return _check_finite(model, t, str(method), _count(steps, "steps"), str(step_size),
                         str(exploration), _exact_text(initial_q, "initial_q"),
                         _count(max_episode_steps, "max_episode_steps"),
                         bool(truncation_terminal), [str(x) for x in (start_states or [])], v,
                         _count(seeds, "seeds"), str(seed), _count(threads, "threads"),
                         float(alpha), float(min_visits), bool(partial))
