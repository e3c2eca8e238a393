"""W1 with two reward components (docs/performance.md, "Towards --method auto"): its reward
split into max(r, 0) and min(r, 0), written as a .qdm through the Python module.

    PYTHONPATH=build/python /usr/bin/python3 bench/make_w1k2.py W1.txt W1k2.qdm
"""
import sys
import numpy as np, qdecomp, time
with open(sys.argv[1]) as f:
    S, A, gamma = f.readline().split()
    d = np.loadtxt(f)
S, A = int(S), int(A)
s, a, s2 = (d[:, i].astype(np.int64) for i in range(3))
csr, rw = [], []
for act in range(A):
    m = a == act
    indptr = np.concatenate([[0], np.cumsum(np.bincount(s[m], minlength=S))])
    csr.append((d[m, 3], s2[m], indptr))
    r = d[m, 4]
    # two components: the reward split into its positive and negative parts
    rw.append(np.stack([np.maximum(r, 0), np.minimum(r, 0)], axis=1))
t = time.perf_counter()
m = qdecomp.from_arrays(csr, rw, float(gamma), components=["gain", "loss"])
m.write(sys.argv[2], comment="W1 with its reward split into max(r, 0) and min(r, 0)")
print("built and written", time.perf_counter() - t)
