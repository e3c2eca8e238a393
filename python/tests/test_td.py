"""qdecomp.td_fixed_point: the hand-derived case of tests/solvers/td_fixed_point_test.cpp, the
array and file inputs giving the same answer as the CLI, and refusals.

PYTHONPATH=build/python /usr/bin/python3 -m pytest -q python/tests/test_td.py
"""
import json
import os
import subprocess

import numpy as np
import pytest

import qdecomp

ROOT = os.environ.get("QDECOMP_ROOT", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("QDECOMP_CLI", os.path.join(ROOT, "build", "qdecomp"))

MODEL = ("qdecomp-model 1\ngamma 1\nstates 2\nactions 2 a0 a1\ncomponents 1 r\nterminal 1\n"
         "t 0 0 0 1/2 1\nt 0 0 1 1/2 1\nt 0 1 1 1 0\n")
BIAS = "qdecomp-features 1\nfeatures 1 bias\nphi 0 a0 1\nphi 0 a1 1\n"


def _files(tmp_path):
    m = tmp_path / "two.qdm"
    m.write_text(MODEL)
    f = tmp_path / "bias.qdf"
    f.write_text(BIAS)
    return m, f


def test_hand_derived_case_from_an_array_and_a_file(tmp_path):
    m, f = _files(tmp_path)
    model = qdecomp.read_model(str(m))
    phi = np.ones((2, 2, 1))  # state 1 is terminal: its rows are ignored
    # pi uniform: rho(0) = 4/3, d = (2/3, 2/3), theta = 2/3, Q^pi = (4/3, 0) (derived in the
    # C++ test)
    a = qdecomp.td_fixed_point(model, phi, epsilon=1)
    b = qdecomp.td_fixed_point(model, f, epsilon="1")
    for r in (a, b):
        assert r["status"] == "converged" and r["accuracy"] == "exact"
        assert r["theta_text"] == [["2/3"]]
        assert r["theta"][0, 0] == 2 / 3
        assert r["projection_weights"][0, 0] == 2 / 3
        assert r["td_bias"]["rms"][0] == pytest.approx(2 / 3, rel=1e-15)
        assert r["pair_weight"][0, 1] == 2 / 3
        assert np.isnan(r["pair_weight"][1, 0])
        assert r["q_pi"][0, 0, 0] == 4 / 3
    # the CLI agrees
    out = subprocess.run([CLI, "td-fixed-point", str(m), "--features", str(f), "--epsilon", "1",
                          "--format", "json"], capture_output=True, text=True, check=True).stdout
    doc = json.loads(out)
    assert doc["components"][0]["theta"][0]["text"] == a["theta_text"][0][0]
    # pi given as actions: a0 at state 0 (pi*): theta = Q^pi(0, a0) = 2
    c = qdecomp.td_fixed_point(model, phi, policy=[0, -1])
    assert c["theta_text"] == [["2"]]


def test_a_singular_system_and_refusals(tmp_path):
    m, _ = _files(tmp_path)
    model = qdecomp.read_model(str(m))
    onehot = np.zeros((2, 2, 2))
    onehot[0, 0, 0] = onehot[0, 1, 1] = 1
    r = qdecomp.td_fixed_point(model, onehot)  # pi* never takes a1
    assert r["status"] == "singular"
    assert "exploring policy" in r["message"]
    assert "theta" not in r
    with pytest.raises(qdecomp.InputError, match="shape"):
        qdecomp.td_fixed_point(model, np.ones((2, 2)))
    with pytest.raises(qdecomp.InputError, match="not finite"):
        qdecomp.td_fixed_point(model, np.full((2, 2, 1), np.nan))
    with pytest.raises(qdecomp.InputError, match="epsilon"):
        qdecomp.td_fixed_point(model, np.ones((2, 2, 1)), epsilon=2)
    with pytest.raises(qdecomp.InputError, match="weighting"):
        qdecomp.td_fixed_point(model, np.ones((2, 2, 1)), weighting="stationary")
    with pytest.raises(qdecomp.InputError, match="policy"):
        qdecomp.td_fixed_point(model, np.ones((2, 2, 1)), policy="pi+")
    with pytest.raises(qdecomp.InputError, match="not available|action"):
        qdecomp.td_fixed_point(model, np.ones((2, 2, 1)), policy=[5, -1])
