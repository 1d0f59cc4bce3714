"""M, the muscle element in the multibody simulator (model/muscle.py, solver/muscles.py).

A 4 kg shank on a hinge, a knee extensor across it, against closed forms: the moment arm
−∂l_MTU/∂φ of Geyer & Herr's path laws, the static torque balance of a held shank, and the
energy of a passive drop through the muscle, booked between the skeleton, the tendon, the
parallel elasticity and the fibre.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from amputee_gym.model import model_from_dict
from amputee_gym.model import ModelError
from amputee_gym.solver.hht import Settings
from amputee_gym.solver.simulator import Simulator

SHANK_MASS, SHANK_HALF = 4.0, 0.25  # kg, m (the centre 0.25 m below the hinge)
MUSCLE = {"name": "ext", "type": "M", "nodes": ["a", "gb"], "max_isometric_force": 3000.0,
          "optimal_fiber_length": 0.08, "tendon_slack_length": 0.23, "r1": 0.05, "rho1": 0.7, "phi_ref1": 1.3,
          "arm1": 0, "sign1": -1.0, "activation": 0.01, "fiber_damping": 0.01}


def rig(muscle: dict | None = None, angle_deg: float = 90.0) -> dict:
    """A fixed base and a shank hinged to it, placed ``angle_deg`` from hanging."""
    return {"name": "muscle_rig", "description": "a shank on a hinge, a muscle across it",
            "nodes": ["ga", "gc", "gb", "a", "c", "b"],
            "elements": [
                {"name": "base", "type": "R", "nodes": ["ga", "gc", "gb"], "m": 1.0, "J": 0.1, "la": 0.1, "lb": 0.1},
                {"name": "knee", "type": "H", "nodes": ["gb", "a"]},
                {"name": "shank", "type": "R", "nodes": ["a", "c", "b"], "m": SHANK_MASS, "J": 0.05,
                 "la": SHANK_HALF, "lb": SHANK_HALF},
                MUSCLE | (muscle or {})],
            "fix": [{"node": "gc", "coord": c, "value": 0.0} for c in ("x", "y", "theta")],
            "placing": {"ref": {"node": "gc", "x": 0.0, "y": 0.0},
                        "chain": [{"element": "base", "from": "gc", "angle_deg": 0.0},
                                  {"element": "shank", "from": "a", "angle_deg": angle_deg}]}}


KEYS = ("ext.length", "ext.lengthening_speed", "ext.tendon_force", "ext.power")


def outputs(sim: Simulator, aux: dict) -> dict[str, float]:
    """The muscle element's kernel outputs in ``aux``."""
    return {k: sim.cs.output(aux, k) for k in KEYS}


def knee_angle(sim: Simulator, s) -> float:
    return float(sim.cs.positions(s.z, s.p)[sim.cs.index("a", "theta")])


@pytest.mark.parametrize("path", [
    {"arm1": 0, "sign1": -1.0, "phi_ref1": 1.3},
    {"arm1": 1, "sign1": 1.0, "phi_ref1": 0.6, "phi_max1": 0.9},
], ids=["constant_arm", "cosine_arm"])
def test_path_length_is_geyer_herrs_and_the_moment_arm_its_derivative(path):
    sim = Simulator(model_from_dict(rig(path, angle_deg=40.0)))
    s = sim.reset()
    phi = knee_angle(sim, s)
    out = outputs(sim, sim.aux(s))
    rho, r = MUSCLE["rho1"], MUSCLE["r1"]
    if path["arm1"] == 0:
        dl = path["sign1"] * rho * r * (phi - path["phi_ref1"])
        arm = -path["sign1"] * rho * r
    else:
        pm = path["phi_max1"]
        dl = path["sign1"] * rho * r * (math.sin(phi - pm) - math.sin(path["phi_ref1"] - pm))
        arm = -path["sign1"] * rho * r * math.cos(phi - pm)
    assert out["ext.length"] == pytest.approx(0.08 + 0.23 + dl, rel=1e-12)
    # the rig's one coordinate is the knee's angle: at 1 rad/s the muscle lengthens at −arm m/s
    assert sim.cs.n == 1 and s.z[0] == pytest.approx(phi)
    moving = outputs(sim, sim.cs.aux(s.z, np.ones(1), s.p))
    assert moving["ext.lengthening_speed"] == pytest.approx(-arm, rel=1e-12)
    assert moving["ext.power"] == pytest.approx(-moving["ext.tendon_force"] * -arm, rel=1e-12)
    # and its generalized torque is the tendon's pull on that arm (g is the left side of
    # M z̈ + g = 0, so an applied torque enters it negated)
    g_with = outputs(sim, sim.cs.aux(s.z, np.zeros(1), s.p))
    p = s.p.copy()
    p[sim.cs.param("ext.fiber_length")] = 10.0 * 0.08 - 1e-9  # a fibre so long the tendon is slack
    assert outputs(sim, sim.cs.aux(s.z, np.zeros(1), p))["ext.tendon_force"] == 0.0
    zero = np.zeros(1)
    f_with = sim.cs.state_forces(s.z, zero, zero, s.lam, s.p)[0][0]
    f_without = sim.cs.state_forces(s.z, zero, zero, s.lam, p)[0][0]
    assert -(f_with - f_without) == pytest.approx(g_with["ext.tendon_force"] * arm, rel=1e-9)


@pytest.mark.parametrize("pennation", [0.0, 0.25])
def test_a_rigid_tendon_pulls_with_the_units_fibre_force(pennation):
    """rigid_tendon = 1: the element's symbolic pull at (φ, φ̇, a) against the numeric
    unit's rigid-tendon outputs (MuscleTendonUnit with rigid_tendon=True, checked against
    OpenSim in tests/test_muscle_opensim.py for the same rules)."""
    sim = Simulator(model_from_dict(rig({"rigid_tendon": 1, "pennation_angle": pennation, "phi_ref1": 1.0},
                                        angle_deg=70.0)))
    s = sim.reset()
    unit = sim.muscles.items[0].unit
    assert unit.rigid_tendon
    rng = np.random.default_rng(3)
    for _ in range(40):
        a, rate = rng.uniform(0.0, 1.0), rng.uniform(-40.0, 40.0)  # ṽ to ±1.5: every branch of f_V
        p = s.p.copy()
        p[sim.cs.param("ext.activation")] = a
        out = outputs(sim, sim.cs.aux(s.z, np.array([rate]), p))
        ref = unit.outputs(a, out["ext.length"], out["ext.lengthening_speed"])
        assert out["ext.tendon_force"] == pytest.approx(ref["tendon_force"], rel=1e-9, abs=1e-9)


def test_rigid_tendon_is_ms_and_zero_or_one():
    with pytest.raises(ModelError, match="rigid_tendon = 0.5 must be 0"):
        model_from_dict(rig({"rigid_tendon": 0.5}))
    with pytest.raises(ModelError, match="an MD element's tendon is compliant"):
        model_from_dict(rig({"type": "MD", "rigid_tendon": 1}))


def test_a_held_shank_balances_its_weight_on_the_moment_arm():
    """Excited at 0.3, the shank settles where F ρ r = m g l_c sin φ."""
    sim = Simulator(model_from_dict(rig({"activation": 0.3, "fiber_damping": 0.1}, angle_deg=60.0)),
                    Settings(dt=0.002))
    s = sim.reset()
    p = s.p.copy()
    p[sim.cs.param("ext.excitation")] = 0.3
    sim.set_params(p)
    for _ in range(2000):
        s = sim.step()
    phi = knee_angle(sim, s)
    out = outputs(sim, sim.aux(s))
    torque = out["ext.tendon_force"] * MUSCLE["rho1"] * MUSCLE["r1"]
    assert torque == pytest.approx(SHANK_MASS * 9.81 * SHANK_HALF * math.sin(phi), rel=5e-3)
    assert abs(s.zd).max() < 1e-3
    # and the still fibre balances the tendon at rest
    r = sim.muscles.rates(s.p, sim.aux(s))["ext"]
    unit = sim.muscles.items[0].unit
    still = unit.fiber_forces(r["activation"], r["fiber_length"], 0.0)["along_tendon"]
    assert still == pytest.approx(r["tendon_force"], rel=1e-3)


def drop(dt: float, kind: str = "M", rigid: bool = False) -> dict[str, float]:
    """A passive shank falling from horizontal onto the muscle (``rigid``: its tendon rigid):
    the largest ledger error [J] of skeleton + tendon + parallel elasticity + fibre absorption
    over 1 s, the skeleton's own balance error [J], and the drop's potential energy [J]."""
    sim = Simulator(model_from_dict(rig({"type": kind, "rigid_tendon": int(rigid)})), Settings(dt=dt, alpha=0.0))
    s = sim.reset()
    unit = sim.muscles.items[0].unit
    c = unit.curves

    def stored(s) -> tuple[float, dict]:
        r = sim.muscles.rates(s.p, sim.aux(s))["ext"]
        tendon = unit.max_isometric_force * unit.tendon_slack_length * float(
            c.tendon_force_length_integral(r["tendon_length"] / unit.tendon_slack_length))
        parallel = unit.max_isometric_force * unit.optimal_fiber_length * float(
            c.passive_force_length_integral(r["fiber_length"] / unit.optimal_fiber_length))
        return tendon + parallel, r

    E0, V0 = sim.total_energy(s), sim.energies(s)["V"]
    m0, r = stored(s)
    absorbed, worst, v_min, l_prev = 0.0, 0.0, V0, r["fiber_length"]
    for _ in range(round(1.0 / dt)):
        s = sim.step()
        m, r = stored(s)
        absorbed += (r["active"] + r["damping"]) * (r["fiber_length"] - l_prev)
        l_prev = r["fiber_length"]
        v_min = min(v_min, sim.energies(s)["V"])
        worst = max(worst, abs(sim.total_energy(s) - E0 + m - m0 + absorbed))
    return {"ledger": worst, "skeleton": abs(sim.energy_balance_error(s)), "drop": V0 - v_min,
            "metabolic": s.energy.metabolic}


@pytest.mark.slow
def test_passive_drop_ledger_closes_at_a_fine_step_and_converges():
    fine, coarse = drop(0.0001), drop(0.002)
    assert fine["ledger"] / fine["drop"] < 0.01
    # the fibre's step after the skeleton's loses ½ k_T Δl_M² a step: first order in dt
    assert 0.05 < coarse["ledger"] / coarse["drop"] < 0.15
    assert coarse["ledger"] / fine["ledger"] == pytest.approx(20.0, rel=0.3)
    # the skeleton's own ledger (the muscle's work as an actuator's) closes at either step
    assert coarse["skeleton"] < 1e-2 and fine["skeleton"] < 1e-4


@pytest.mark.slow
def test_passive_drop_through_a_rigid_tendon_closes_at_the_2_ms_step():
    """With the fibre's force a function of q and q̇ inside the implicit step, no fibre state
    lags: the ledger closes to 1 % at 2 ms; its residue is the fibre work's one-sided sum."""
    coarse, fine = drop(0.002, rigid=True), drop(0.0005, rigid=True)
    assert coarse["ledger"] / coarse["drop"] < 0.01
    assert coarse["ledger"] / fine["ledger"] == pytest.approx(4.0, rel=0.2)  # first order


def test_state_keeps_the_muscle_and_its_metabolic_energy(tmp_path):
    from amputee_gym.solver.state import State
    sim = Simulator(model_from_dict(rig()), Settings(dt=0.002))
    sim.reset()
    for _ in range(100):
        s = sim.step()
    assert s.energy.metabolic > 0
    s.save(tmp_path / "s.npz")
    back = State.load(tmp_path / "s.npz")
    assert back.energy.metabolic == s.energy.metabolic
    assert back.p[sim.cs.param("ext.fiber_length")] == s.p[sim.cs.param("ext.fiber_length")]
    a = sim.step()
    sim.set_state(back)
    b = sim.step()
    assert np.array_equal(a.z, b.z) and a.energy.metabolic == b.energy.metabolic


@pytest.mark.parametrize("bad, match", [
    ({"arm1": 2}, r"arm1 = 2.0 must be 0 \(constant\) or 1 \(cosine\)"),
    ({"sign1": 0.5}, r"sign1 = 0.5 must be \+1 or -1"),
    ({"r1": 0.9}, r"r1 = 0.9 must be \[0, 0.5\] m"),
    ({"tau": 0.0}, "tau = 0.0 must be > 0"),
    ({"fiber_damping": 0.0}, "fiber_damping = 0.0 must be > 0"),
    ({"max_isometric_force": 0.0}, "max_isometric_force = 0.0 must be a positive number"),
    ({"activation": 1.5}, r"activation = 1.5 must lie in \[0, 1\]"),
])
def test_bad_muscle_numbers_are_named(bad, match):
    with pytest.raises(ModelError, match=match):
        model_from_dict(rig(bad))


def test_a_model_with_muscles_advances_step_by_step_in_python():
    from amputee_gym.solver.control import unsupported
    a = Simulator(model_from_dict(rig()), Settings(dt=0.002))
    b = Simulator(model_from_dict(rig()), Settings(dt=0.002))
    a.reset()
    b.reset()
    assert "muscle elements" in unsupported(a)
    sa = a.advance(50)
    for _ in range(50):
        sb = b.step()
    assert np.array_equal(sa.z, sb.z) and sa.energy.metabolic == sb.energy.metabolic


def test_a_state_saved_before_muscles_loads_with_no_metabolic_energy(tmp_path):
    from amputee_gym.solver.state import State
    sim = Simulator(model_from_dict(rig()), Settings(dt=0.002))
    s = sim.reset()
    s.save(tmp_path / "s.npz")
    with np.load(tmp_path / "s.npz") as d:
        old = {k: d[k] for k in d.files}
    old["energy"] = old["energy"][:8]  # the ledger as it was saved without the metabolic entry
    np.savez(tmp_path / "old.npz", **old)
    assert State.load(tmp_path / "old.npz").energy.metabolic == 0.0


@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "python"])
def test_a_fibre_that_cannot_balance_stops_the_step_naming_the_muscle(compiled):
    from amputee_gym.solver.muscles import MuscleStepError, _compiled_row
    sim = Simulator(model_from_dict(rig()), Settings(dt=0.002))
    assert sim.muscles.compiled
    sim.muscles.compiled = compiled
    s = sim.reset()
    p = s.p.copy()
    p[sim.cs.param("ext.excitation")] = 1.0
    sim.set_params(p)
    from dataclasses import replace
    item = sim.muscles.items[0]
    sim.muscles.items[0] = replace(item, unit=replace(item.unit, tendon_slack_length=0.5))
    sim.muscles._prm[0] = _compiled_row(sim.muscles.items[0])  # the compiled step's copy of the unit
    with pytest.raises(MuscleStepError, match="muscle 'ext'"):
        sim.step()
