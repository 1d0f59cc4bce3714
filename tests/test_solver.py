"""The HHT-α Newton-Raphson solver against independent truth (physics.md §4, §8)."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from amputee_gym.model import load_model, model_from_dict, place
from amputee_gym.solver import Settings, Simulator, SolverError, State

G = 9.81
H_TOL = 1e-9  # constraint residual bound [m] for every run


def _pendulum_run(theta0_deg, dt, alpha, duration, formulation="reduced", newton="auto"):
    m = load_model("pendulum", placing={"ref": {"node": "a"},
                                        "chain": [{"element": "bar", "from": "a", "angle_deg": theta0_deg}]})
    sim = Simulator(m, Settings(dt=dt, alpha=alpha, newton=newton), formulation=formulation)
    sim.reset()
    out = sim.run(duration)
    th = out["q"][:, sim.cs.index("c", "theta")]
    return out, th


def _pendulum_ode(theta0, t_eval):
    # minimal-coordinate ODE of a point mass on a 1 m massless rod: θ'' = −(g/l) sin θ
    sol = solve_ivp(lambda t, y: [y[1], -G * math.sin(y[0])], (0, t_eval[-1]), [theta0, 0.0],
                    rtol=1e-10, atol=1e-12, t_eval=t_eval, method="DOP853")
    return sol.y[0]


@pytest.mark.parametrize("alpha, formulation, newton", [(0.0, "reduced", "auto"), (-0.05, "reduced", "auto"),
                                                        (-0.05, "full", "simplified")])
def test_large_amplitude_pendulum_matches_the_ode_and_the_elliptic_period(alpha, formulation, newton):
    # the last case: absolute coordinates with simplified Newton (factors kept across iterations)
    out, th = _pendulum_run(170.0, 1e-3, alpha, 10.0, formulation, newton)
    ref = _pendulum_ode(math.radians(170.0), out["t"])
    # the absolute-coordinate form is another O(h²) discretisation: 1.09e-4 rad after
    # 10 s at 1 ms, with full and simplified Newton alike (they agree to 1e-11)
    assert np.abs(th - ref).max() < (1e-4 if formulation == "reduced" else 1.5e-4)
    assert out["h_res"].max() < H_TOL
    # period from successive upward zero crossings of θ, linearly interpolated
    t = out["t"]
    idx = np.where((th[:-1] < 0) & (th[1:] >= 0))[0]
    tc = t[idx] - th[idx] * (t[idx + 1] - t[idx]) / (th[idx + 1] - th[idx])
    period = np.diff(tc).mean()
    k2 = math.sin(math.radians(170.0) / 2) ** 2
    T_exact = 4.0 * math.sqrt(1.0 / G) * ellipk(k2)
    assert period == pytest.approx(T_exact, rel=2e-4)


@pytest.mark.parametrize("alpha", [0.0, -0.1])
def test_second_order_convergence(alpha):
    errs = []
    dts = [4e-3, 2e-3, 1e-3]
    for dt in dts:
        out, th = _pendulum_run(90.0, dt, alpha, 2.0)
        errs.append(np.abs(th - _pendulum_ode(math.pi / 2, out["t"])).max())
    order = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    assert 1.8 <= order <= 2.2, (errs, order)


def _slow_period_double_pendulum():
    # linearised about the hanging rest: M θ'' + K θ = 0 for two uniform 1 m, 1 kg bars
    m, l, J = 1.0, 1.0, 1.0 / 12
    M = np.array([[J + m * (l / 2) ** 2 + m * l**2, m * l * l / 2], [m * l * l / 2, J + m * (l / 2) ** 2]])
    K = np.diag([m * G * l / 2 + m * G * l, m * G * l / 2])
    w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
    return 2 * math.pi / math.sqrt(w2.min())


@pytest.mark.slow
def test_double_pendulum_energy_drift_with_alpha_zero():
    sim = Simulator(load_model("double_pendulum"), Settings(dt=1e-3, alpha=0.0))
    s = sim.reset()
    E0 = sim.total_energy(s)
    E_rest = -1.0 * G * 0.5 - 1.0 * G * 1.5  # both bars hanging at rest [J]
    T_slow = _slow_period_double_pendulum()
    n_steps = int(100 * T_slow / 1e-3)
    worst = 0.0
    for k in range(n_steps):
        sim.step()
        if k % 50 == 0:
            worst = max(worst, abs(sim.total_energy(sim.state) - E0))
    assert worst / (E0 - E_rest) < 1e-4


def _elastic_pendulum(k=1e6):
    return model_from_dict({
        "name": "elastic_pendulum",
        "nodes": ["a", "c", "b"],
        "elements": [
            {"name": "spring", "type": "S", "nodes": ["a", "c", "b"], "m": 0.0, "J": 0.0, "la": 0.0,
             "k": k, "L0": 1.0},
            {"name": "bob", "type": "R", "nodes": ["b"], "m": 1.0},
        ],
        "fix": [{"node": "a", "coord": "x"}, {"node": "a", "coord": "y"}],
        "placing": {"ref": {"node": "a"}, "chain": [{"element": "spring", "from": "a", "angle_deg": 20.0}]},
    })


def test_alpha_damps_a_stiff_spring_mode_and_keeps_the_slow_mode():
    k, m = 1e6, 1.0
    model = _elastic_pendulum(k)
    results = {}
    for alpha in (-0.3, 0.0):
        sim = Simulator(model, Settings(dt=1e-3, alpha=alpha))
        q = place(model)
        th = math.radians(20.0)
        L_static = 1.0 + m * G * math.cos(th) / k
        delta = 1e-3  # extra stretch: the stiff mode's energy is ½ k δ² = 0.5 J
        L = L_static + delta
        ib = model.nodes.index("b")
        q[3 * ib: 3 * ib + 2] = (L * math.sin(th), -L * math.cos(th))
        q[3 * ib + 2] = th
        s = sim.reset(sim.initial_state(q=q, qd=np.zeros_like(q)))
        E0 = sim.total_energy(s)
        E_rest = -m * G * (1.0 + m * G / k) + 0.5 * k * (m * G / k) ** 2
        slow0 = E0 - 0.5 * k * delta**2 - E_rest
        out = sim.run(3.0)
        ix, iy = 3 * ib, 3 * ib + 1
        Ls = np.hypot(out["q"][:, ix], out["q"][:, iy])
        tail = Ls[-200:]
        fast_amp = (tail.max() - tail.min()) / 2
        results[alpha] = (fast_amp, (out["E"][-1] - E_rest) / slow0)
        assert out["h_res"].max() < H_TOL
    fast, slow_ratio = results[-0.3]
    assert fast < 0.05 * 1e-3  # radial amplitude down from 1 mm to under 5 %
    assert slow_ratio == pytest.approx(1.0, abs=0.01)
    assert results[0.0][0] > 0.5 * 1e-3  # and it is α that does it


def _spring_mass(with_damper, k=800.0, m=2.0, c=4.0):
    els = [
        {"name": "spring", "type": "S", "nodes": ["a", "c1", "b"], "m": 0.0, "J": 0.0, "la": 0.05, "k": k, "L0": 0.5},
        {"name": "mass", "type": "R", "nodes": ["b"], "m": m},
    ]
    nodes = ["a", "c1", "b"]
    chain = [{"element": "spring", "from": "a", "angle_deg": 0.0}]
    if with_damper:
        # the damper has its own end nodes, hinged to the spring's: elements that
        # share a node share its rotation, which would weld them (and make one
        # rotation constraint redundant)
        els += [{"name": "damper", "type": "D", "nodes": ["a2", "c2", "b2"], "m": 0.0, "J": 0.0, "la": 0.05, "c": c},
                {"name": "top", "type": "H", "nodes": ["a", "a2"]}, {"name": "bottom", "type": "H", "nodes": ["b", "b2"]}]
        nodes += ["a2", "c2", "b2"]
        chain.append({"element": "damper", "from": "a2", "to": "b2", "angle_deg": 0.0})
    return model_from_dict({"name": "spring_mass" + ("_damper" if with_damper else ""), "nodes": nodes,
                            "elements": els, "fix": [{"node": "a", "coord": "x"}, {"node": "a", "coord": "y"}],
                            "placing": {"ref": {"node": "a"}, "chain": chain}})


@pytest.mark.parametrize("with_damper", [False, True])
def test_spring_mass_and_spring_damper_against_analytic(with_damper):
    k, m, c = 800.0, 2.0, 4.0
    model = _spring_mass(with_damper, k, m, c)
    sim = Simulator(model, Settings(dt=5e-4, alpha=0.0))
    q = place(model)
    ib = model.nodes.index("b")
    y0 = -0.6
    q[3 * ib + 1] = y0
    sim.reset(sim.initial_state(q=q, qd=np.zeros_like(q)))
    out = sim.run(2.0)
    y = out["q"][:, 3 * ib + 1]
    t = out["t"]
    y_eq = -(0.5 + m * G / k)
    w = math.sqrt(k / m)
    A = y0 - y_eq
    if with_damper:
        zeta = c / (2 * math.sqrt(k * m))
        wd = w * math.sqrt(1 - zeta**2)
        exact = y_eq + A * np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t))
    else:
        exact = y_eq + A * np.cos(w * t)
    assert np.abs(y - exact).max() < 1e-3 * abs(A)
    assert out["h_res"].max() < H_TOL
    assert np.abs(out["balance"]).max() < 1e-3 * 0.5 * k * A**2


def test_hinge_friction_decays_exponentially():
    J, cf, w0 = 0.2, 0.3, 5.0
    model = model_from_dict({
        "name": "friction_disc", "nodes": ["g", "a", "c", "b"],
        "elements": [
            {"name": "disc", "type": "R", "nodes": ["a", "c", "b"], "m": 1.0, "J": J, "la": 0.0, "lb": 0.5},
            {"name": "axle", "type": "H", "nodes": ["g", "a"], "friction": cf},
        ],
        "fix": [{"node": "g", "coord": c} for c in ("x", "y", "theta")],
        "placing": {"ref": {"node": "g"}, "chain": [{"element": "disc", "from": "a", "angle_deg": 0.0}],
                    "rates": {"disc": w0}},
    })
    sim = Simulator(model, Settings(dt=1e-3))
    s = sim.initial_state()
    s.p[sim.cs.param("gravity.y")] = 0.0
    s = sim.reset(sim.make_state(s.z, s.zd, s.p, s.active))
    out = sim.run(3.0)
    rate = out["zd"][:, sim.cs.z_names.index("c.theta")] if "c.theta" in sim.cs.z_names else None
    qd = np.array([sim.cs.phi_jacobian(z, s.p) @ zd for z, zd in zip(out["z"], out["zd"])])
    rate = qd[:, sim.cs.index("c", "theta")]
    exact = w0 * np.exp(-cf * out["t"] / J)
    assert np.abs(rate - exact).max() < 1e-5 * w0
    # all the lost kinetic energy is booked as dissipated work
    assert abs(out["balance"][-1]) < 1e-6 * 0.5 * J * w0**2


def _four_bar_closed_form(theta1, C_prev):
    """Coupler-rocker joint C from the crank angle by circle intersection, and the
    branch nearest the previous C (continuity)."""
    A, D = np.zeros(2), np.array([1.0, 0.0])
    a, b, c = 0.4, 1.0, 0.8
    B = A + a * np.array([math.sin(theta1), -math.cos(theta1)])
    d = np.linalg.norm(D - B)
    x = (d**2 + b**2 - c**2) / (2 * d)
    yv = math.sqrt(max(b**2 - x**2, 0.0))
    u = (D - B) / d
    nrm = np.array([-u[1], u[0]])
    C1, C2 = B + x * u + yv * nrm, B + x * u - yv * nrm
    C = C1 if np.linalg.norm(C1 - C_prev) < np.linalg.norm(C2 - C_prev) else C2
    return B, C


@pytest.mark.parametrize("formulation, newton", [("reduced", "auto"), ("full", "full"), ("full", "simplified")])
def test_four_bar_follows_closed_form_kinematics(formulation, newton):
    sim = Simulator(load_model("four_bar"), Settings(dt=1e-3, newton=newton), formulation=formulation)
    s = sim.reset()
    out = sim.run(3.0)
    cs = sim.cs
    i1 = cs.index("cc", "theta")
    ic = (cs.index("C3", "x"), cs.index("C3", "y"))
    C_prev = out["q"][0, list(ic)]
    worst_pos = worst_vel = 0.0
    for q, z, zd in zip(out["q"], out["z"], out["zd"]):
        B, C = _four_bar_closed_form(q[i1], C_prev)
        C_prev = C
        worst_pos = max(worst_pos, np.linalg.norm(q[list(ic)] - C))
        # velocities: v_C = v_B + ω2 × (C − B) = ω3 × (C − D), with v_B from the crank rate
        qd = cs.phi_jacobian(z, s.p) @ zd
        w1 = qd[i1]
        vB = 0.4 * w1 * np.array([math.cos(q[i1]), math.sin(q[i1])])
        rBC, rDC = C - B, C - np.array([1.0, 0.0])
        perp = lambda r: np.array([-r[1], r[0]])  # noqa: E731  ω × r in 2D
        w2, w3 = np.linalg.solve(np.c_[perp(rBC), -perp(rDC)], -vB)
        worst_vel = max(worst_vel, abs(qd[cs.index("cr", "theta")] - w3))
    assert worst_pos < 1e-8
    # index-3 HHT enforces h = 0 exactly but B q̇ = 0 only to O(h²): ~1e-4 rad/s
    # against rates of several rad/s at h = 1 ms
    assert worst_vel < 5e-4
    assert out["h_res"].max() < H_TOL


@pytest.mark.parametrize("name", ["double_pendulum", "four_bar"])
def test_reduced_and_full_trajectories_converge_to_each_other(name):
    """Both formulations are second-order discretisations of one DAE: from the same
    state their difference is O(h²). (The issue asks 1e-8 over 2 s at any dt; two
    different discretisations meet that only for h ≲ 1e-5 s, see the issue note.)"""
    model = load_model(name)
    diffs = []
    for dt in (2e-3, 1e-3):
        R = Simulator(model, Settings(dt=dt), formulation="reduced")
        F = Simulator(model, Settings(dt=dt), formulation="full")
        sr = R.reset()
        q = R.cs.positions(sr.z, sr.p)
        qd = R.cs.phi_jacobian(sr.z, sr.p) @ sr.zd
        F.reset(F.initial_state(q=q, qd=qd))
        for _ in range(int(round(2.0 / dt))):
            R.step()
            F.step()
        qr = R.cs.positions(R.state.z, R.state.p)
        qf = F.cs.positions(F.state.z, F.state.p)
        massive = F.cs.masses > 0
        diffs.append(np.abs(qr - qf)[massive].max())
    assert diffs[1] < 5e-4
    assert 3.0 < diffs[0] / diffs[1] < 5.0, diffs


def test_state_copy_save_restore_replays_exactly(tmp_path):
    sim = Simulator(load_model("four_bar"), Settings(dt=1e-3))
    sim.reset()
    for _ in range(100):
        sim.step()
    snap = sim.state.copy()
    snap.save(tmp_path / "s.npz")
    a = sim.run(0.2)
    sim.reset(snap)
    b = sim.run(0.2)
    sim.reset(State.load(tmp_path / "s.npz"))
    c = sim.run(0.2)
    assert np.array_equal(a["z"], b["z"]) and np.array_equal(a["z"], c["z"])


def test_newton_failure_cuts_then_raises_naming_time_and_step():
    sim = Simulator(load_model("pendulum"), Settings(dt=1e-2, max_iter=3, max_cuts=2, tol_r=1e-30))  # unreachable
    s0 = sim.reset()
    with pytest.raises(SolverError) as exc:
        sim.step()
    msg = str(exc.value)
    assert "t = 0 s" in msg and "h = 0.0025 s" in msg and "residual" in msg
    assert sim.state.t == s0.t and np.all(np.isfinite(sim.state.z))
    assert [e.kind for e in sim.events] == ["step_cut", "step_cut"]


def test_newton_setting_is_checked_and_auto_picks_by_size():
    with pytest.raises(ValueError, match="newton = 'modified'; valid"):
        Settings(newton="modified")
    st = Settings()
    assert not st.simplified_for(18) and st.simplified_for(206)
    assert Settings(newton="full").simplified_for(206) is False
    assert Settings(newton="simplified").simplified_for(3) is True


def test_compiled_step_matches_the_python_reference():
    model = load_model("four_bar")
    runs = []
    for compiled in (True, False):
        sim = Simulator(model, Settings(dt=1e-3), compiled_step=compiled)
        sim.reset()
        runs.append(sim.run(0.5)["z"])
    assert np.abs(runs[0] - runs[1]).max() < 1e-12
