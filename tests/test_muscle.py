"""The Hill muscle–tendon unit (amputee_gym/muscle) against closed forms.

The Geyer & Herr (2010) curves are checked against the model's formulas written in its own
variables (lengths in metres, velocities in m/s, v_max negative as Geyer signs it), as Thatte &
Geyer's public model codes them (nitishthatte/Neuromuscular-Transfemoral-Prosthesis-Model,
NeuroMuscularLibrary.slx, the "Hill Muscle" block; the paper itself could not be read here),
the unit's forces against the isometric and isotonic results that follow from them, and the
fixed-step scheme against a fine reference. OpenSim checks the De Groote–Fregly set (test_muscle_opensim.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from amputee_gym.muscle import (DeGrooteActivation, DeGrooteFregly2016, FirstOrderActivation, GeyerHerr2010,
                                MuscleTendonUnit, simulate)

GH = GeyerHerr2010()
DGF = DeGrooteFregly2016()


# ---- Geyer & Herr (2010), in the model's variables ----------------------------
def model_f_l(l_ce: float, l_opt: float) -> float:
    w, c = 0.56, math.log(0.05)
    return math.exp(c * abs((l_ce - l_opt) / (l_opt * w)) ** 3)


def model_f_v(v_ce: float, v_max: float) -> float:
    """v_ce < 0 shortening, up to v_ce = −v_max lengthening; v_max < 0 (Geyer's sign)."""
    K, N = 5.0, 1.5
    if v_ce < 0:
        return (v_max - v_ce) / (v_max + K * v_ce)
    return N + (N - 1) * (v_max + v_ce) / (7.56 * K * v_ce - v_max)


def model_f_se(l_se: float, l_slack: float) -> float:
    eps = (l_se - l_slack) / l_slack
    return (eps / 0.04) ** 2 if eps > 0 else 0.0


@pytest.mark.parametrize("l_ce", [0.03, 0.05, 0.08, 0.1, 0.12, 0.15, 0.17])
def test_geyer_herr_force_length_is_the_models(l_ce):
    l_opt = 0.1
    assert GH.active_force_length(l_ce / l_opt) == pytest.approx(model_f_l(l_ce, l_opt), rel=1e-12)


def test_geyer_herr_force_length_is_five_percent_at_its_width():
    assert GH.active_force_length(np.array([0.44, 1.56])) == pytest.approx([0.05, 0.05], rel=1e-12)


@pytest.mark.parametrize("v_ce", [-1.2, -0.9, -0.6, -0.3, -0.05, 0.0, 0.05, 0.3, 0.9, 1.2])
def test_geyer_herr_force_velocity_is_the_models(v_ce):
    v_max = -12.0 * 0.1  # 12 l_opt/s, signed as Geyer signs it
    assert GH.force_velocity(v_ce / abs(v_max)) == pytest.approx(model_f_v(v_ce, v_max), rel=1e-12)
    f = model_f_v(v_ce, v_max)
    if 0.0 < f:
        assert GH.force_velocity_inverse(f) * abs(v_max) == pytest.approx(v_ce, abs=1e-12)


def test_geyer_herr_force_velocity_ends_at_zero_and_n_then_rises_steeply():
    assert GH.force_velocity(-1.0) == pytest.approx(0.0, abs=1e-15)
    assert GH.force_velocity(0.0) == 1.0
    assert GH.force_velocity(1.0) == pytest.approx(1.5, rel=1e-15)
    assert GH.force_velocity(1.2) == pytest.approx(1.5 + 0.2 / 0.01, rel=1e-12)
    assert GH.force_velocity_inverse(np.array([1.5 + 0.2 / 0.01])) == pytest.approx([1.2], rel=1e-12)


def test_geyer_herr_buffer_pushes_below_one_minus_w():
    assert GH.buffer_force_length(np.array([0.44, 1.0])) == pytest.approx([0.0, 0.0], abs=1e-15)
    assert GH.buffer_force_length(0.44 - 0.28) == pytest.approx(1.0, rel=1e-12)  # one F_max at w/2 further


def test_geyer_herr_fibre_balance_scales_the_parallel_elasticity_by_f_v():
    """Geyer's balance f_V = (f_SE + f_BE)/(a f_L + f_PE): a stretched passive fibre
    lengthening at ṽ carries f_PE f_V(ṽ)."""
    mtu = MuscleTendonUnit(1000.0, 0.1, 0.2, max_contraction_velocity=12.0, curves=GH, rigid_tendon=True)
    v = 0.3 * 1.2
    out = mtu.outputs(0.0, 0.2 + 0.12, v)
    assert out["tendon_force"] == pytest.approx(1000.0 * (0.2 / 0.56) ** 2 * model_f_v(v, -1.2), rel=1e-12)


@pytest.mark.parametrize("strain", [-0.02, 0.0, 0.01, 0.04, 0.06])
def test_geyer_herr_tendon_is_quadratic_in_strain(strain):
    l_slack = 0.26
    assert GH.tendon_force_length(1.0 + strain) == pytest.approx(model_f_se(l_slack * (1 + strain), l_slack),
                                                                 rel=1e-12, abs=1e-15)
    if strain > 0:
        assert GH.tendon_length(GH.tendon_force_length(1.0 + strain)) == pytest.approx(1.0 + strain, rel=1e-12)


@pytest.mark.parametrize("curves", [GH, DGF], ids=["geyer_herr", "degroote_fregly"])
def test_curve_derivatives_and_integrals_are_their_curves(curves):
    x = np.linspace(0.35, 1.65, 27) + 1e-3  # off the Geyer–Herr kinks at 0.44 and 1
    h = 1e-6
    for f, df in ((curves.active_force_length, curves.active_force_length_derivative),
                  (curves.passive_force_length, curves.passive_force_length_derivative),
                  (curves.buffer_force_length, curves.buffer_force_length_derivative)):
        assert df(x) == pytest.approx((f(x + h) - f(x - h)) / (2 * h), rel=1e-6, abs=1e-6)
    v = np.array([-0.9, -0.4, -0.1, 0.1, 0.4, 0.9, 1.3])
    assert curves.force_velocity_derivative(v) == pytest.approx(
        (curves.force_velocity(v + h) - curves.force_velocity(v - h)) / (2 * h), rel=1e-6)
    lt = np.array([1.005, 1.02, 1.04, 1.06])
    assert curves.tendon_force_length_derivative(lt) == pytest.approx(
        (curves.tendon_force_length(lt + h) - curves.tendon_force_length(lt - h)) / (2 * h), rel=1e-6)
    # the integrals, by the trapezoidal rule on a fine grid from a length where both vanish
    grid = np.linspace(1.0, 1.6, 60001)
    trap = lambda y: float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(grid)))  # noqa: E731
    assert curves.passive_force_length_integral(1.6) - curves.passive_force_length_integral(1.0) == pytest.approx(
        trap(curves.passive_force_length(grid)), rel=1e-7)
    tgrid = np.linspace(1.0, 1.06, 60001)
    y = curves.tendon_force_length(tgrid)
    assert curves.tendon_force_length_integral(1.06) == pytest.approx(
        float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(tgrid))), rel=1e-7)


# ---- the unit -----------------------------------------------------------------------------
@pytest.mark.parametrize("curves", [GH, DGF], ids=["geyer_herr", "degroote_fregly"])
def test_full_activation_at_optimal_length_gives_max_isometric_force(curves):
    mtu = MuscleTendonUnit(4000.0, 0.05, 0.4, curves=curves, rigid_tendon=True)
    out = mtu.outputs(1.0, 0.45, 0.0)
    assert out["active"] == pytest.approx(4000.0, rel=1e-12)
    passive = 0.0 if curves is GH else 4000.0 * float(DGF.passive_force_length(1.0))
    assert out["tendon_force"] == pytest.approx(4000.0 + passive, rel=1e-12)


@pytest.mark.parametrize("v_over_vmax", [-0.75, -0.5, -0.25, -0.1])
def test_rigid_unit_shortening_at_a_speed_pulls_with_hills_hyperbola(v_over_vmax):
    """At l_opt, full activation, no pennation: F = F_max (v_max − v)/(v_max + K v) (Geyer's signs)."""
    l_opt, v_max = 0.1, 12.0
    mtu = MuscleTendonUnit(1500.0, l_opt, 0.3, max_contraction_velocity=v_max, curves=GH, rigid_tendon=True)
    v = v_over_vmax * v_max * l_opt
    assert mtu.outputs(1.0, 0.4, v)["tendon_force"] == pytest.approx(1500.0 * model_f_v(v, -v_max * l_opt), rel=1e-12)


def test_pennation_keeps_the_fibre_width_and_closes_the_geometry():
    mtu = MuscleTendonUnit(3000.0, 0.08, 0.25, pennation_angle_at_optimal=0.3)
    for l_mtu in (0.30, 0.32, 0.34):
        l_m = mtu.equilibrium_fiber_length(0.6, l_mtu)
        out = mtu.outputs(0.6, l_mtu, 0.0, l_m)
        assert l_m * math.sin(out["pennation_angle"]) == pytest.approx(0.08 * math.sin(0.3), rel=1e-12)
        assert out["tendon_length"] + l_m * math.cos(out["pennation_angle"]) == pytest.approx(l_mtu, rel=1e-12)
        # at equilibrium the still fibre's pull along the tendon is the tendon's
        still = mtu.fiber_forces(0.6, l_m, 0.0)
        assert still["along_tendon"] == pytest.approx(out["tendon_force"], rel=1e-9)
        assert out["fiber_velocity"] == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("damping", [0.0, 0.1])
def test_compliant_unit_relaxes_to_its_equilibrium(damping):
    """From activation 0.1 and its balance, excited at 0.7: the fibre shortens against the
    tendon and settles where the still fibre pulls as the stretched tendon does."""
    mtu = MuscleTendonUnit(3000.0, 0.1, 0.2, fiber_damping=damping)
    out = simulate(mtu, lambda t: 0.7, lambda t: 0.31, lambda t: 0.0, 0.5, 0.01, 0.1)
    assert out["fiber_length"][0] > out["fiber_length"][-1] + 0.003  # it moved
    l_end = out["fiber_length"][-1]
    assert out["activation"][-1] == pytest.approx(0.7, abs=1e-6)
    assert mtu.fiber_forces(0.7, l_end, 0.0)["along_tendon"] == pytest.approx(mtu.tendon_force(0.31, l_end), rel=1e-6)


def test_damped_fibre_velocity_tends_to_the_closed_form():
    """The bracketed Newton solve with β → 0 gives f_V⁻¹'s velocity."""
    plain = MuscleTendonUnit(3000.0, 0.1, 0.2)
    damped = MuscleTendonUnit(3000.0, 0.1, 0.2, fiber_damping=1e-9)
    for l_m in (0.1010, 0.1016, 0.1020):  # about the balance at a = 0.5, 0.1016 m
        assert damped.fiber_velocity(0.5, 0.31, 0.0, l_m) == pytest.approx(plain.fiber_velocity(0.5, 0.31, 0.0, l_m),
                                                                           rel=1e-6, abs=1e-9)


def test_fixed_step_follows_the_integrated_unit():
    """The fixed-step scheme at 0.1 ms against SciPy's Radau on the same histories."""
    mtu = MuscleTendonUnit(2000.0, 0.11, 0.10, max_contraction_velocity=12.0, curves=GH,
                           activation=FirstOrderActivation(0.01), fiber_damping=0.01)
    u = lambda t: 0.05 if t < 0.1 or t >= 0.35 else 1.0  # noqa: E731
    pos = lambda t: 0.21 + 0.0275 * math.sin(4 * math.pi * t)  # noqa: E731
    vel = lambda t: 0.0275 * 4 * math.pi * math.cos(4 * math.pi * t)  # noqa: E731
    ref = simulate(mtu, u, pos, vel, 0.5, 0.01, 0.05)
    h, a, l_m = 0.0001, 0.05, mtu.equilibrium_fiber_length(0.05, pos(0.0), vel(0.0))
    forces = []
    for i in range(5000):
        t1 = (i + 1) * h
        a, l_m = mtu.step(u(i * h), a, l_m, pos(t1), vel(t1), h)
        if (i + 1) % 100 == 0:
            forces.append(mtu.tendon_force(pos(t1), l_m))
    assert np.max(np.abs(np.array(forces) - ref["tendon_force"][1:])) / 2000.0 < 0.01


@pytest.mark.parametrize("curves", [GeyerHerr2010(), DeGrooteFregly2016()], ids=["geyer", "dgf"])
@pytest.mark.parametrize("pennation", [0.0, 0.3])
def test_the_fibre_step_is_backward_euler_on_the_fibre_velocity(curves, pennation):
    """The step's l_M' (solved in the fibre's velocity) satisfies l_M' = l_M + h v_M(a', l_M'),
    with v_M from :meth:`fiber_velocity`'s own solve (Newton on the fibre's balance)."""
    rng = np.random.default_rng(7)
    mtu = MuscleTendonUnit(3000.0, 0.1, 0.3, max_contraction_velocity=12.0, curves=curves,
                           activation=FirstOrderActivation(0.01), fiber_damping=0.01,
                           pennation_angle_at_optimal=pennation)
    for _ in range(60):
        u, a, l_m = rng.uniform(0, 1), rng.uniform(0, 1), rng.uniform(0.07, 0.13)
        l_mtu, v_mtu, h = rng.uniform(0.37, 0.43), rng.uniform(-0.5, 0.5), float(rng.choice([1e-4, 2e-3]))
        a1, l1 = mtu.step(u, a, l_m, l_mtu, v_mtu, h)
        assert l1 == pytest.approx(l_m + h * mtu.fiber_velocity(a1, l_mtu, v_mtu, l1), abs=1e-12)


@pytest.mark.parametrize("call, match", [
    (lambda m: m.step(1.5, 0.1, 0.1, 0.31, 0.0, 0.002), r"excitation u = 1.5 must lie in \[0, 1\]"),
    (lambda m: m.step(0.5, 0.1, 0.1, 0.31, 0.0, -0.002), "h = -0.002 must be a positive number"),
    (lambda m: m.step(0.5, 0.1, 0.1, 0.09, 0.0, 0.002), "leaves the fibre no room"),
    (lambda m: m.equilibrium_fiber_length(0.5, 0.15), "is not longer than the tendon's slack length"),
    (lambda m: MuscleTendonUnit(3000.0, 0.1, 0.2, rigid_tendon=True).outputs(0.5, 0.15, 0.0),
     "not longer than the rigid tendon's"),
    (lambda m: m.fiber_velocity(0.0, 0.31, 0.0, 0.1), "give fiber_damping > 0 or an activation > 0"),
])
def test_impossible_states_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call(MuscleTendonUnit(3000.0, 0.1, 0.2))


@pytest.mark.parametrize("law", [FirstOrderActivation(0.01), DeGrooteActivation(0.015, 0.06, 10.0)],
                         ids=["first_order", "degroote"])
def test_activation_advance_matches_its_ode(law):
    from scipy.integrate import solve_ivp
    for u, a0 in ((1.0, 0.05), (0.05, 0.9), (0.4, 0.4)):
        ref = solve_ivp(lambda t, y: [law.derivative(u, y[0])], (0, 0.05), [a0], rtol=1e-12, atol=1e-14).y[0, -1]
        a = a0
        for _ in range(25):
            a = law.advance(u, a, 0.002)
        assert a == pytest.approx(ref, abs=1e-8)


def test_first_order_activation_is_exact_over_one_long_step():
    law = FirstOrderActivation(0.01)
    assert law.advance(1.0, 0.0, 0.03) == pytest.approx(1.0 - math.exp(-3.0), rel=1e-15)


def test_fixed_step_fibre_scheme_against_a_fine_reference():
    """The 2 ms backward-Euler fibre step against a 0.1 ms one, on the stiffest of Geyer's
    units (HFL: a tendon shorter than its fibre; F_max 2000 N, l_opt 0.11 m, l_slack 0.10 m,
    as Thatte & Geyer's BodyMechParams.m) under an excitation step and a 2 Hz stretch of
    ±0.25 l_opt; docs/results.md §18 has the figures of every unit."""
    mtu = MuscleTendonUnit(2000.0, 0.11, 0.10, max_contraction_velocity=12.0, curves=GH,
                           activation=FirstOrderActivation(0.01), fiber_damping=0.01)
    errors = fixed_step_error(mtu, 0.002, 0.0001)
    assert errors["tendon_force_per_fmax"] < 0.05
    assert errors["fiber_length_per_lopt"] < 0.01


def fixed_step_error(mtu: MuscleTendonUnit, h: float, h_ref: float, t_end: float = 0.6) -> dict[str, float]:
    """The largest differences of the fixed-step scheme at step ``h`` from the same scheme at
    ``h_ref``, at the coarse steps' ends: tendon force per F_max, fibre length per l_opt."""
    def excitation(t: float) -> float:
        return 0.05 if t < 0.1 or t >= 0.35 else 1.0

    l0, amp = mtu.optimal_fiber_length + mtu.tendon_slack_length, 0.25 * mtu.optimal_fiber_length

    def length(t: float) -> tuple[float, float]:
        w = 2 * math.pi * 2.0
        return l0 + amp * math.sin(w * t), amp * w * math.cos(w * t)

    def run(step: float) -> np.ndarray:
        n = round(t_end / step)
        a, l_m = 0.05, mtu.equilibrium_fiber_length(0.05, *length(0.0))
        rows = []
        for i in range(n):
            t0, t1 = i * step, (i + 1) * step
            a, l_m = mtu.step(excitation(t0), a, l_m, *length(t1), step)
            rows.append((mtu.tendon_force(length(t1)[0], l_m), l_m))
        return np.array(rows)

    coarse, fine = run(h), run(h_ref)
    fine = fine[round(h / h_ref) - 1::round(h / h_ref)]
    d = np.abs(coarse - fine).max(axis=0)
    return {"tendon_force_per_fmax": d[0] / mtu.max_isometric_force, "fiber_length_per_lopt": d[1] / mtu.optimal_fiber_length}


@pytest.mark.parametrize("bad, match", [
    (dict(max_isometric_force=-1.0), "max_isometric_force = -1.0 must be a positive number"),
    (dict(optimal_fiber_length=float("nan")), "optimal_fiber_length"),
    (dict(pennation_angle_at_optimal=2.0), r"pennation_angle_at_optimal = 2.0 must lie in \[0, 1.4\)"),
    (dict(fiber_damping=-0.1), "fiber_damping"),
    (dict(curves="geyer"), "must be a DeGrooteFregly2016 or a GeyerHerr2010"),
])
def test_bad_parameters_are_named(bad, match):
    kw = dict(max_isometric_force=1000.0, optimal_fiber_length=0.1, tendon_slack_length=0.2) | bad
    with pytest.raises(ValueError, match=match):
        MuscleTendonUnit(**kw)


def test_a_unit_too_short_for_a_taut_tendon_balances_with_the_tendon_slack():
    """At l_MTU = l_slack + 0.3 l_opt the fibre, with the tendon just taut, sits deep in its
    buffer (0.3 < 1 − w) and pushes: no tendon force balances it. The fibre then lengthens
    and the tendon goes slack, and the balance is the fibre's own zero force, where a f_L
    equals the buffer's push (Geyer & Herr's curves, f_PE = 0 below l_opt): an independent
    root of the model's formulas."""
    from scipy.optimize import brentq

    l_opt, l_slack, a = 0.1, 0.2, 0.01
    mtu = MuscleTendonUnit(3000.0, l_opt, l_slack, curves=GH)
    l_mtu = l_slack + 0.3 * l_opt
    l_m = mtu.equilibrium_fiber_length(a, l_mtu)
    root = brentq(lambda x: a * model_f_l(x * l_opt, l_opt) - ((0.44 - x) / 0.28) ** 2, 0.3, 0.44, xtol=1e-14)
    assert l_m / l_opt == pytest.approx(root, abs=1e-9) and l_m > l_mtu - l_slack
    out = mtu.outputs(a, l_mtu, 0.0, l_m)
    assert out["tendon_force"] == 0.0 and out["tendon_length"] < l_slack
    a1, l1 = mtu.step(a, a, l_m, l_mtu, 0.0, 0.002)  # a balance: the fibre stays
    assert l1 == pytest.approx(l_m, abs=1e-9)
