"""Your learner judged by qdecomp three ways, in the few lines a user writes (docs/oracle.md):
    PYTHONPATH=build/python /usr/bin/python3 examples/judge_my_learner.py [BUG]
The learner is examples/numpy_learner.py (plain numpy; BUG one of its MUTANTS, or none).
Prints one verdict line per route; python/tests/test_mutants.py asserts them."""
import os
import sys

import numpy as np

import qdecomp

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy_learner as mine  # noqa: E402  (your learner)

bug = sys.argv[1] if len(sys.argv) > 1 else None
model = qdecomp.from_arrays(mine.P, mine.R, mine.GAMMA, terminal=mine.TERMINAL)
settings = dict(step_size="visit-count:1:0.7", exploration="glie:100", initial_q=5,
                max_episode_steps=mine.MAX_EPISODE_STEPS, start_states=[0])
# 1. step by step: every transition, action, alpha and update, replayed exactly
trace = qdecomp.TraceWriter(model, "local-q", **settings)
mine.run("local-q", 2000, seed=1, bug=bug, trace=trace)
print("trace:", qdecomp.check_trace(model, trace.text(), keep_going=True)["report"].strip())
# 2. the tables of 10 runs against the exact limit Q~_j (local Q-learning's)
tables = np.stack([mine.run("local-q", 20000, seed=100 + k, bug=bug)[0] for k in range(10)])
r = qdecomp.check(model, tables, "selfish", alpha=1e-6, allowance=0.05)
print("tables:", r["verdict"], r["counts"], "closer to", r["closer_to"])
# 3. before convergence: 20 runs of 300 steps against qdecomp's own learner
early = np.stack([mine.run("local-q", 300, seed=200 + k, bug=bug)[0] for k in range(20)])
f = qdecomp.check_finite(model, early, "local-q", 300, seeds=30, alpha=1e-6, **settings)
print("finite:", f["verdict"], f["counts"])
