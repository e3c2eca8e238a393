"""`qdecomp.check` of 30 runs of a 100,000 x 9 table (docs/performance.md, "Python module").

    PYTHONPATH=build/python /usr/bin/python3 bench/python_check_bench.py W1.txt

W1.txt: ../shared/bench/gen_mdp.py W1 (100,000 states, 9 actions, one component). The model
is built with from_arrays (CSR triples, untimed); the tables are Q~ (solved first with value
iteration to 1e-6) plus independent normal noise of sd 0.01, 30 runs (numpy seed 1). Timed:
the first check (which solves the references, value iteration to 1e-6), the same check again
(references kept in the model), and a check of the tables with 10 entries moved by 1.
"""

import sys
import time

import numpy as np

import qdecomp


def main():
    with open(sys.argv[1]) as f:
        S, A, gamma = f.readline().split()
        d = np.loadtxt(f, dtype=np.float64)
    S, A = int(S), int(A)
    s, a, s2 = (d[:, i].astype(np.int64) for i in range(3))
    csr, rewards = [], []
    for act in range(A):
        m = a == act
        indptr = np.concatenate([[0], np.cumsum(np.bincount(s[m], minlength=S))])
        csr.append((d[m, 3], s2[m], indptr))
        rewards.append(d[m, 4].reshape(-1, 1))
    model = qdecomp.from_arrays(csr, rewards, float(gamma), components=["r"])
    q = qdecomp.solve(model, "selfish", method="vi", tolerance=1e-6)["selfish"]["q"]
    tables = q[None] + np.random.default_rng(1).normal(0, 0.01, size=(30,) + q.shape)
    opts = dict(method="vi", solver_tolerance=1e-6)
    for label, t in (("first check (solves the references)", tables),
                     ("the same check again (references kept)", tables)):
        t0 = time.perf_counter()
        r = qdecomp.check(model, t, "selfish", **opts)
        print(f"{label}: {time.perf_counter() - t0:.2f} s, {r['counts']}")
    bad = tables.copy()
    bad[:, 0, :10, 0] += 1.0
    t0 = time.perf_counter()
    r = qdecomp.check(model, bad, "selfish", **opts)
    print(f"10 entries moved by 1: {time.perf_counter() - t0:.2f} s, {r['counts']}")


if __name__ == "__main__":
    main()
