"""The derived and compiled equations (physics.md §3)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from amputee_gym.equations import compile_model, derive
from amputee_gym.model import load_model, shipped_models
from amputee_gym.solver import Simulator
from amputee_gym.solver.hht import active_rows
from amputee_gym.solver.start import consistent_accelerations


def test_source_pendulum_matrices():
    """M = m l², f = m g l sin θ, Ct = 0, Kt = m g l cos θ (the source's check, physics.md §3)."""
    m, l, g = 1.0, 1.0, 9.81  # amputee_gym/models/pendulum.yaml: point-like bar, c at 1 m
    s = derive(load_model("pendulum"), "reduced")
    assert len(s.z) == 1 and s.h.shape[0] == 0
    th = s.z[0]
    vals = {sym: v for name, sym, v in s.params}
    vals[[sym for name, sym, _ in s.params if name == "gravity.y"][0]] = -g
    for angle in (-2.0, 0.3, 1.7):
        sub = {**vals, th: angle}
        assert float(s.M[0].subs(sub)) == pytest.approx(m * l**2, rel=1e-14)
        assert float(s.f[0].subs(sub)) == pytest.approx(m * g * l * np.sin(angle), rel=1e-12)
        assert s.Ct[0] == 0
        assert float(s.Kf[0].subs(sub)) == pytest.approx(m * g * l * np.cos(angle), rel=1e-12)


def _random_state(cs, rng):
    z = rng.uniform(-1.0, 1.0, cs.n)
    zd = rng.uniform(-2.0, 2.0, cs.n)
    zdd = rng.uniform(-5.0, 5.0, cs.n)
    lam = rng.uniform(-3.0, 3.0, cs.m)
    p = cs.default_params(0.05)
    for name in cs.param_names:
        if name.endswith(".active"):
            p[cs.param(name)] = 1.0  # penalty springs on, so their tangents are checked too
    return z, zd, zdd, lam, p


def _fd_check(cs, rng, formulation):
    eps = 1e-6
    for trial in range(3):
        z, zd, zdd, lam, p = _random_state(cs, rng)
        cs.evaluate(z, zd, zdd, lam, p)
        Ct, Kf, Km, B = cs.Ct.copy(), cs.Kf.copy(), cs.Km.copy(), cs.B.copy()
        Ct_fd, Kf_fd, Km_fd = np.zeros_like(Ct), np.zeros_like(Kf), np.zeros_like(Km)
        B_fd = np.zeros_like(B)
        for j in range(cs.n):
            d = np.zeros(cs.n)
            d[j] = eps
            vals = []
            for sgn in (1, -1):
                cs.evaluate(z, zd + sgn * d, zdd, lam, p)
                vals.append(cs.f.copy())
            Ct_fd[:, j] = (vals[0] - vals[1]) / (2 * eps)
            vals = []
            for sgn in (1, -1):
                cs.evaluate(z + sgn * d, zd, zdd, lam, p)
                vals.append((cs.f + cs.B.T @ lam, cs.M @ zdd, cs.h.copy()))
            Kf_fd[:, j] = (vals[0][0] - vals[1][0]) / (2 * eps)
            Km_fd[:, j] = (vals[0][1] - vals[1][1]) / (2 * eps)
            B_fd[:, j] = (vals[0][2] - vals[1][2]) / (2 * eps)
        for name, A, F in (("Ct", Ct, Ct_fd), ("Kt", Kf, Kf_fd), ("dMqdd/dq", Km, Km_fd), ("B", B, B_fd)):
            scale = max(1.0, np.abs(F).max(initial=0.0))
            err = np.abs(A - F).max(initial=0.0) / scale
            assert err < 1e-6, f"{cs.model.name} ({formulation}) {name}: FD mismatch {err:.2e}"


@pytest.mark.parametrize("name", sorted(shipped_models()))
@pytest.mark.parametrize("formulation", ["reduced", "full"])
def test_tangents_match_finite_differences(name, formulation):
    cs = compile_model(load_model(name), formulation)
    _fd_check(cs, np.random.default_rng(7), formulation)


def _largest_model():
    return max(shipped_models(), key=lambda n: len(load_model(n).nodes))


@pytest.mark.slow
def test_second_process_loads_the_largest_model_from_cache(tmp_path):
    name = _largest_model()
    env = dict(os.environ, AMPUTEE_GYM_CACHE=str(tmp_path), AMPUTEE_GYM_QUIET="1")
    code = (
        "import json, sys; from amputee_gym.model import load_model; "
        "from amputee_gym.equations import compile_model; "
        f"cs = compile_model(load_model({name!r})); "
        "print(json.dumps({'cache': cs.info.from_cache, 's': cs.info.seconds}))"
    )
    runs = [json.loads(subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                                      text=True).stdout) for _ in range(2)]
    assert runs[0]["cache"] is False and runs[1]["cache"] is True
    assert runs[1]["s"] < runs[0]["s"]


def test_generator_version_is_part_of_the_cache_key(monkeypatch):
    from amputee_gym.equations import compiled

    m = load_model("pendulum")
    k1 = compiled.cache_key(m, "reduced")
    monkeypatch.setattr(compiled, "GENERATOR_VERSION", "test-other")
    assert compiled.cache_key(m, "reduced") != k1
    assert compiled.cache_key(m, "full") != k1


@pytest.mark.parametrize("name", ["double_pendulum", "four_bar"])
def test_reduced_and_full_agree_on_consistent_states(name):
    """The full form's consistent accelerations and residual at the reduced form's
    consistent state, mapped to absolute coordinates, agree (physics.md §3)."""
    model = load_model(name)
    R = Simulator(model, formulation="reduced")
    F = Simulator(model, formulation="full")
    sr = R.reset()
    csr, csf = R.cs, F.cs
    rng = np.random.default_rng(3)
    for trial in range(3):
        zd = sr.zd + rng.normal(0, 1.0, csr.n)
        rows_r = active_rows(csr, sr.active)
        csr.evaluate(sr.z, zd, sr.zdd, sr.lam, sr.p)
        # project the random velocity onto B ż = 0 so that the state is consistent
        Br = csr.B[rows_r]
        zd = zd - np.linalg.pinv(Br) @ (Br @ zd) if len(rows_r) else zd
        zdd_r, lam_r = consistent_accelerations(csr, sr.z, zd, sr.p, rows_r)
        q = csr.positions(sr.z, sr.p)
        Phi = csr.phi_jacobian(sr.z, sr.p)
        eps = 1e-6
        dPhi = (csr.phi_jacobian(sr.z + eps * zd, sr.p) - csr.phi_jacobian(sr.z - eps * zd, sr.p)) / (2 * eps)
        qd = Phi @ zd
        qdd_from_r = Phi @ zdd_r + dPhi @ zd
        zf, zdf = csf.z_from_q(q), csf.z_from_q(qd)
        pf = csf.default_params()
        rows_f = active_rows(csf, frozenset())
        zdd_f, lam_f = consistent_accelerations(csf, zf, zdf, pf, rows_f)
        qdd_f = np.zeros(csf.nq)
        qdd_f[csf.z_index] = zdd_f
        # compare the accelerations of every massive coordinate (massless ones are
        # not part of the reduced dynamics' content)
        massive = csf.masses > 0
        assert np.abs(qdd_f[massive] - qdd_from_r[massive]).max() < 1e-7
        # the reduced-form residual M q̈ + f + Bᵀλ vanishes there, and so does the full one
        csf.evaluate(zf, zdf, np.ascontiguousarray(qdd_from_r[csf.z_index]), lam_f, pf)
        res_f = csf.M @ qdd_from_r[csf.z_index] + csf.f + csf.B[rows_f].T @ lam_f[rows_f]
        assert np.abs(res_f[csf.masses[csf.z_index] > 0]).max() < 1e-6
