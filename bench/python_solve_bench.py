"""The Python path against the CLI on the same model (docs/performance.md, "Python module").

    PYTHONPATH=build/python /usr/bin/python3 bench/python_solve_bench.py W1.txt [W1.qdm]

W1.txt is the sparse-mdp text of ../shared/bench/gen_mdp.py (one reward component); W1.qdm
the same model converted by ../shared/bench/to_qdm.py. Timed: (1) qdecomp.from_arrays on the
model as CSR triples, one per action, with per-transition rewards (the arrays are parsed from
the text first, timed apart);
(2) qdecomp.solve(what="optimal", method="vi", tolerance=1e-6); (3) with the .qdm given, the CLI
`build/qdecomp solve W1.qdm --what optimal --method vi --tolerance 1e-6 --format csv -o
FILE` as a whole process. Prints seconds and the peak RSS of this process.
"""

import os
import resource
import subprocess
import sys
import time

import numpy as np

import qdecomp


def load(path):
    with open(path) as f:
        S, A, gamma = f.readline().split()
        data = np.loadtxt(f, dtype=np.float64)
    return int(S), int(A), gamma, data


def main():
    txt = sys.argv[1]
    qdm = sys.argv[2] if len(sys.argv) > 2 else None
    t0 = time.perf_counter()
    S, A, gamma, d = load(txt)
    t_parse = time.perf_counter() - t0
    s = d[:, 0].astype(np.int64)
    a = d[:, 1].astype(np.int64)
    s2 = d[:, 2].astype(np.int64)
    p = d[:, 3]
    r = d[:, 4]
    # CSR triples, one per action, with the per-transition rewards aligned (rows sorted by
    # state within an action: the file is sorted by s, then a)
    csr, rewards = [], []
    for act in range(A):
        m = a == act
        indptr = np.concatenate([[0], np.cumsum(np.bincount(s[m], minlength=S))])
        csr.append((p[m], s2[m], indptr))
        rewards.append(r[m].reshape(-1, 1))
    t1 = time.perf_counter()
    model = qdecomp.from_arrays(csr, rewards, float(gamma), components=["r"])
    t_build = time.perf_counter() - t1
    t2 = time.perf_counter()
    res = qdecomp.solve(model, "optimal", method="vi", tolerance=1e-6)
    t_solve = time.perf_counter() - t2
    cert = res["optimal"]["certificate"]
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"parse text (numpy, untimed part): {t_parse:.1f} s")
    print(f"from transition arrays: {t_build:.1f} s")
    print(f"solve optimal (vi, 1e-6): {t_solve:.1f} s, {cert['status']}, bound {cert['bound']:.3g}")
    print(f"python total (build + solve): {t_build + t_solve:.1f} s, peak RSS {rss:.0f} MB")
    if qdm:
        cli = os.environ.get("QDECOMP_CLI", "build/qdecomp")
        out = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"qdecomp_bench_{os.getpid()}.csv")
        t3 = time.perf_counter()
        subprocess.run([cli, "solve", qdm, "--what", "optimal", "--method", "vi", "--tolerance",
                        "1e-6", "--format", "csv", "-o", out], check=True)
        os.remove(out)
        print(f"CLI solve (whole process): {time.perf_counter() - t3:.1f} s")


if __name__ == "__main__":
    main()
