"""A tabular learner in plain numpy that knows nothing of qdecomp, with the classic bugs that
qdecomp's oracle must catch (docs/oracle.md, "What qdecomp catches, and how"). The tests
(python/tests/test_mutants.py) run every mutant through check_trace, check and check_finite
and assert the route and the hint; examples/judge_my_learner.py shows the user's side.

The world (arrays P[a, s, s'], R[s, a, s', K], built here and given to qdecomp.from_arrays):
    s0: stay  -> s0               pays (1, 0)
        leave -> s1               pays (0, 3)
        jump  -> T                pays (0, 0)
    s1: stay  -> T (1/2), s0 (1/2) pays (0, 1) into T, (0, 0) back to s0
        leave -> T                pays (1, 0)
        (jump unavailable at s1)
    T terminal; gamma = 9/10; episodes start at s0 and are cut after 8 steps.

The learner (docs/learners.md): local Q / local Sarsa (one table per component, table j fed
r_j), global Q / global Sarsa (one table fed sum_j r_j); epsilon-greedy on the sum of the
tables, epsilon = c / (c + n(s)) with n(s) the decisions made at s before; alpha = 1 / n(s,
a)^0.7 with n(s, a) counting this update; lowest index among tied greedy actions; Sarsa picks
a' at s' before its update, Q-learning after; a truncation bootstraps through s'.
"""

import numpy as np

S, A, K = 3, 3, 2
STAY, LEAVE, JUMP = 0, 1, 2
P = np.zeros((A, S, S))
P[STAY, 0, 0] = 1.0
P[LEAVE, 0, 1] = 1.0
P[JUMP, 0, 2] = 1.0
P[STAY, 1, 2] = 0.5
P[STAY, 1, 0] = 0.5
P[LEAVE, 1, 2] = 1.0
R = np.zeros((S, A, S, K))
R[0, STAY, 0] = [1, 0]
R[0, LEAVE, 1] = [0, 3]
R[1, STAY, 2] = [0, 1]
R[1, LEAVE, 2] = [1, 0]
GAMMA = 0.9
TERMINAL = np.array([False, False, True])
AVAILABLE = P.sum(axis=2).T > 0  # [s, a]
MAX_EPISODE_STEPS = 8
OMEGA = 0.7


class World:
    """The arrays of a world: P[a, s, s'], R[s, a, s', K], gamma, terminal flags, time limit."""

    def __init__(self, P, R, gamma, terminal, max_episode_steps):
        self.P, self.R, self.gamma, self.terminal = P, R, gamma, terminal
        self.max_episode_steps = max_episode_steps
        self.A, self.S, _ = P.shape
        self.K = R.shape[-1]
        self.available = P.sum(axis=2).T > 0  # [s, a]


WORLD = World(P, R, GAMMA, TERMINAL, MAX_EPISODE_STEPS)


def ring(n=10):
    """n states on a ring, no terminal state: 'step' to the next state pays (0, 1), 'jump' to a
    uniformly drawn state pays (1, 0); every state is visited about equally often."""
    Pr = np.zeros((2, n, n))
    Rr = np.zeros((n, 2, n, 2))
    for s in range(n):
        Pr[0, s, (s + 1) % n] = 1.0
        Rr[s, 0, (s + 1) % n] = [0, 1]
        Pr[1, s, :] = 1.0 / n
        Rr[s, 1, :] = [1, 0]
    return World(Pr, Rr, 0.9, np.zeros(n, dtype=bool), 8)


MUTANTS = [
    "sarsa-target", "q-target", "terminal-not-zeroed", "terminal-gamma", "max-unavailable",
    "swapped", "alpha-off-by-one", "alpha-per-state", "alpha-per-step", "eps-per-step",
    "sarsa-a-after-update", "double-terminal-update", "reset-keeps-state", "ties-highest",
    "explored-flag", "command-arbitration", "truncation-terminal",
]


def run(method, steps, seed, bug=None, initial_q=5.0, glie_c=100.0, trace=None, world=WORLD,
        epsilon=None):
    """One run; returns (Q[t, s, a], visits[s, a]). `trace`, if given, gets trace.step(...) for
    every transition (a qdecomp.TraceWriter or TraceChecker). bug: one of MUTANTS or None.
    Exploration: glie with c = glie_c, or the constant `epsilon` when given."""
    P, R, GAMMA, TERMINAL = world.P, world.R, world.gamma, world.terminal
    S, A, K, AVAILABLE = world.S, world.A, world.K, world.available
    MAX_EPISODE_STEPS = world.max_episode_steps
    local = method.startswith("local")
    sarsa = method.endswith("sarsa")
    T = K if local else 1
    rng = np.random.default_rng(seed)
    init = initial_q if local else K * initial_q
    Q = np.full((T, S, A), init)
    if bug != "terminal-not-zeroed":
        Q[:, TERMINAL, :] = 0.0
    updates = np.zeros((S, A), dtype=np.int64)
    state_updates = np.zeros(S, dtype=np.int64)
    decisions = np.zeros(S, dtype=np.int64)
    counter = {"decisions": 0, "steps": 0}

    def greedy(s):
        acts = np.flatnonzero(AVAILABLE[s])
        if bug == "command-arbitration":  # the table with the largest value picks the action
            t = int(np.argmax([Q[t, s, acts].max() for t in range(T)]))
            return int(acts[np.argmax(Q[t, s, acts])])
        total = Q[:, s, acts].sum(axis=0)
        if bug == "ties-highest":
            return int(acts[len(acts) - 1 - np.argmax(total[::-1])])
        return int(acts[np.argmax(total)])

    def choose(s):
        n = counter["decisions"] if bug == "eps-per-step" else decisions[s]
        eps = glie_c / (glie_c + n) if epsilon is None else epsilon
        decisions[s] += 1
        counter["decisions"] += 1
        if rng.random() < eps:
            return int(rng.choice(np.flatnonzero(AVAILABLE[s]))), True
        return greedy(s), False

    def best(t, s):
        acts = np.arange(A) if bug == "max-unavailable" else np.flatnonzero(AVAILABLE[s])
        return Q[t, s, acts].max()

    s = 0
    a, explored = choose(s)
    episode_steps = 0
    for step in range(steps):
        s2 = int(rng.choice(S, p=P[a, s]))
        r = R[s, a, s2].copy()
        episode_steps += 1
        terminal = bool(TERMINAL[s2])
        truncated = not terminal and episode_steps >= MAX_EPISODE_STEPS
        bootstrap = not terminal and not (truncated and bug == "truncation-terminal")
        a2, explored2 = -1, False
        on_next = sarsa or bug == "sarsa-target"  # bootstraps on the next action
        if on_next and bootstrap and bug != "sarsa-a-after-update":
            a2, explored2 = choose(s2)
        updates[s, a] += 1
        state_updates[s] += 1
        n = {"alpha-off-by-one": updates[s, a] + 1, "alpha-per-state": state_updates[s],
             "alpha-per-step": step + 1}.get(bug, updates[s, a])
        alpha = 1.0 / float(n) ** OMEGA  # C pow (numpy int64 ** float differs in the last bit)
        before = Q[:, s, a].copy()
        tables_before = Q.copy() if bug == "sarsa-a-after-update" else None
        for t in range(T):
            reward = (r[1 - t] if bug == "swapped" else r[t]) if local else r.sum()
            if terminal and bug == "terminal-not-zeroed":
                y = reward + GAMMA * Q[t, s2].max()
            elif terminal and bug == "terminal-gamma":
                y = GAMMA * reward
            elif not bootstrap:
                y = reward
            elif on_next and bug != "q-target" and bug != "sarsa-a-after-update":
                y = reward + GAMMA * Q[t, s2, a2]
            else:
                y = reward + GAMMA * best(t, s2)
            Q[t, s, a] += alpha * (y - Q[t, s, a])
            if terminal and bug == "double-terminal-update":
                Q[t, s, a] += alpha * (y - Q[t, s, a])
        if sarsa and bootstrap and bug == "sarsa-a-after-update":
            # a' chosen with the tables after this update; the update then bootstraps on
            # Q(s', a') as it was before (the only difference from the correct learner is when
            # a' is chosen)
            a2, explored2 = choose(s2)
            for t in range(T):
                reward = r[t] if local else r.sum()
                Q[t, s, a] = before[t] + alpha * (reward + GAMMA * tables_before[t, s2, a2]
                                                  - before[t])
        if not on_next and not terminal and not truncated:
            a2, explored2 = choose(s2)
        if trace is not None:
            trace.step(s, a, r, s2, a2, before, Q[:, s, a].copy(), alpha,
                       explored and bug != "explored-flag", terminal, truncated)
        if terminal or truncated:
            s = s2 if (bug == "reset-keeps-state" and not terminal) else 0
            a, explored = choose(s)
            episode_steps = 0
        else:
            s, a, explored = s2, a2, explored2
    return Q, updates
