"""The Python module refuses what it would otherwise have to guess (issue 25, items 3, 16, 17):
every value that Python's truthiness or int() would coerce silently into another model or
another verdict. Each case was a silent wrong result or acceptance in the hostile campaign;
the test names the argument and the refusal."""

import os
import pathlib

import numpy as np
import pytest

import qdecomp

ROOT = os.environ.get("QDECOMP_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
ILLUSION = os.path.join(ROOT, "examples", "illusion.qdm")


def gym(done=True, key0=0, nxt=1):
    """The illusion model as a Gymnasium dictionary: s0 stay -> s0 (1, 0), leave -> T (0, 3)."""
    return {key0: {0: [(1.0, 0, [1, 0], False)], 1: [(1.0, nxt, [0, 3], done)]},
            1: {0: [(1.0, 1, [0, 0], True)]}}


def test_from_gym_terminated_must_be_a_bool():
    m = qdecomp.from_gym(gym(), 0.5)
    assert list(m.terminal) == [False, True]
    assert qdecomp.from_gym(gym(done=np.bool_(True)), 0.5).terminal[1]
    # "False" is truthy, 2 is True, None is False: each would change the model silently
    for bad in ("False", "false", 2, None, 1.0):
        with pytest.raises(qdecomp.InputError, match="terminated: .* is not a bool"):
            qdecomp.from_gym(gym(done=bad), 0.5)


def test_from_gym_keys_and_next_states_are_indices():
    # "0" is state 0 (as JSON writes it); Arabic-Indic zero and "1_0" are taken by int()
    assert qdecomp.from_gym(gym(key0="0"), 0.5).num_states == 2
    for bad in ("\u0660", "1_0", " 0", True, "+0"):
        with pytest.raises(qdecomp.InputError, match="is not an index|is a bool"):
            qdecomp.from_gym(gym(key0=bad), 0.5)
    # two keys naming one index
    d = gym()
    d["0"] = d[0]
    with pytest.raises(qdecomp.InputError, match="name the same index 0"):
        qdecomp.from_gym(d, 0.5)
    with pytest.raises(qdecomp.InputError, match="next state: True is not an index"):
        qdecomp.from_gym(gym(nxt=True), 0.5)


def test_from_arrays_terminal_masks_and_missing_numbers():
    P = np.zeros((2, 3, 3))
    P[0, 0, 0] = P[1, 0, 1] = P[0, 1, 2] = 1.0
    P[0, 2, 2] = 1.0
    R = np.zeros((3, 2, 1))
    # an int 0/1 mask of length S: flags or indices? refused (was read as indices 0 and 1)
    with pytest.raises(qdecomp.InputError, match="could be flags or state indices"):
        qdecomp.from_arrays(P, R, 0.5, terminal=[0, 0, 1])
    assert list(qdecomp.from_arrays(P, R, 0.5, terminal=[False, False, True]).terminal) == \
        [False, False, True]
    assert list(qdecomp.from_arrays(P, R, 0.5, terminal=[2]).terminal) == [False, False, True]
    for bad in ([1.9], [True]):
        with pytest.raises(qdecomp.InputError, match=r"terminal(\[0\]|: shape)"):
            qdecomp.from_arrays(P, R, 0.5, terminal=bad)
    # None is not probability 0
    Po = P.astype(object)
    Po[1, 0, 2] = None
    with pytest.raises(qdecomp.InputError, match="P\\[flat index"):
        qdecomp.from_arrays(Po, R, 0.5, terminal=[2])
    for tol in (-1, float("nan"), float("inf")):
        with pytest.raises(qdecomp.InputError, match="snap_tolerance"):
            qdecomp.from_arrays(P, R, 0.5, terminal=[2], snap=True, snap_tolerance=tol)
    with pytest.raises(qdecomp.InputError, match="snap: 'yes' is not a bool"):
        qdecomp.from_arrays(P, R, 0.5, terminal=[2], snap="yes")


def test_solve_arguments():
    m = qdecomp.read_model(ILLUSION)
    with pytest.raises(qdecomp.InputError, match="exact: 'no' is not a bool"):
        qdecomp.solve(m, exact="no")
    with pytest.raises(qdecomp.InputError, match=r"policy\[0\]: 1.9 is not an action index"):
        qdecomp.solve(m, "evaluate", policy=[1.9, 0])
    with pytest.raises(qdecomp.InputError, match="given with what='optimal'"):
        qdecomp.solve(m, "optimal", policy=[1, 0])
    assert qdecomp.solve(m, "evaluate", policy=[1, 0], exact=True)["evaluate"]


def test_paths_and_files():
    m = qdecomp.read_model(pathlib.Path(ILLUSION))
    assert m.num_states == 2


def test_corrupt_npz_and_missing_trace(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"PK\x03\x04 this is not a zip file")
    with pytest.raises(qdecomp.InputError, match="not a qdecomp .npz file"):
        qdecomp.load_npz(bad)
    m = qdecomp.read_model(ILLUSION)
    with pytest.raises(qdecomp.InputError, match="cannot open the trace"):
        qdecomp.check_trace(m, str(tmp_path / "missing.txt"))


def test_check_finite_counts_are_integers_within_the_cli_ranges():
    m = qdecomp.read_model(ILLUSION)
    tables = np.zeros((3, 2, 2, 2))
    for kw, pattern in ((dict(steps=2.9), "steps: 2.9 is not an integer"),
                        (dict(steps=10**13), "steps = 10000000000000"),
                        (dict(steps=10, seeds=10**7), "seeds = 10000000"),
                        (dict(steps=10, threads=100000), "threads = 100000"),
                        (dict(steps=True), "steps: True is not an integer")):
        args = dict(steps=10)
        args.update(kw)
        steps = args.pop("steps")
        with pytest.raises(qdecomp.InputError, match=pattern):
            qdecomp.check_finite(m, tables, "local-q", steps, **args)


def test_to_arrays_dense_is_from_arrays_layout():
    """to_arrays(dense=True) gives P (A, S, S) and R (S, A, S, K), the layout of from_arrays'
    examples (issue 22, item 9), and reads back to the same model, exact and double."""
    m = qdecomp.read_model(ILLUSION)
    for exact in (False, True):
        d = qdecomp.to_arrays(m, exact=exact, dense=True)
        assert d["P"].shape == (2, 2, 2) and d["R"].shape == (2, 2, 2, 2)
        assert d["P"][1, 0, 1] == 1 and list(d["R"][0, 1, 1]) == [0, 3]
        back = qdecomp.from_arrays(**d)
        a = qdecomp.solve(back, "optimal", exact=True)["optimal"]["q"]
        b = qdecomp.solve(m, "optimal", exact=True)["optimal"]["q"]
        assert repr(a.tolist()) == repr(b.tolist())


def test_paths_with_nul_and_npz_sizes(tmp_path):
    with pytest.raises(qdecomp.InputError, match="NUL character"):
        qdecomp.read_model("examples/illu\0sion.qdm")
    m = qdecomp.read_model(ILLUSION)
    qdecomp.save_npz(m, tmp_path / "m.npz")
    z = dict(np.load(tmp_path / "m.npz"))
    z["num_states"] = np.array(2**40)
    np.savez(tmp_path / "huge.npz", **z)
    with pytest.raises(qdecomp.InputError, match=r"num_states .* is not a count in \[1, 2\^31\)"):
        qdecomp.load_npz(tmp_path / "huge.npz")


def test_check_finite_stops_on_ctrl_c(tmp_path):
    """check_finite releases the GIL while qdecomp's runs learn, and still stops at Ctrl-C:
    issue 25 found it running on 15 s after SIGINT. A run of 10^10 steps is interrupted after
    2 s and must end (KeyboardInterrupt) within 10 s more."""
    import signal
    import subprocess
    import sys
    import time
    script = tmp_path / "long.py"
    script.write_text(
        "import numpy as np, qdecomp\n"
        f"m = qdecomp.read_model({ILLUSION!r})\n"
        "print('started', flush=True)\n"
        "try:\n"
        "    qdecomp.check_finite(m, np.zeros((3, 2, 2, 2)), 'local-q', 10**10, seeds=2)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n")
    p = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                         env=dict(os.environ))
    assert p.stdout.readline().strip() == "started"
    time.sleep(2)
    p.send_signal(signal.SIGINT)
    t0 = time.monotonic()
    out, _ = p.communicate(timeout=60)
    assert time.monotonic() - t0 < 10
    assert "interrupted" in out
