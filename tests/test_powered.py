"""Powered periodic gaits (amputee_gym/walkers/powered.py) against physical laws.

The committed gait (configs/gaits/, from scripts/powered_gait.py) is checked by
simulating its stride here, not by trusting the optimiser's report: it must return to
its start state, and over a stride that returns, the actuator's net work plus what
gravity gave on the way down the slope (m g L sin γ) must equal what the stride lost
(impacts, dissipation, penalty releases).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from amputee_gym.equations.compiled import compile_model
from amputee_gym.model.loader import load_model
from amputee_gym.solver.hht import Settings
from amputee_gym.solver.simulator import Simulator
from amputee_gym.walkers.gait import PoincareMap, find_limit_cycle
from amputee_gym.walkers.powered import HipProfile, PeriodicGaitProblem, load_gait, powered_stride, swing_plus

GAIT = Path(__file__).resolve().parents[1] / "configs" / "gaits" / "amputee_walker_powered.json"


@pytest.fixture(scope="module")
def sim():
    return Simulator(compile_model(load_model("amputee_walker")), Settings(dt=2e-3, locate_release=True))


def test_profile_is_a_sine_series_on_its_window():
    prof = HipProfile({"sound": np.array([10.0, -4.0]), "prosthetic": np.array([0.0, 3.0])},
                      {"sound": 0.5, "prosthetic": 0.4})
    # at the window's middle sin(π/2) = 1 and sin(π) = 0; at a quarter sin(π/4), sin(π/2)
    assert prof.swing_torque("sound", 0.25) == pytest.approx(10.0)
    assert prof.swing_torque("sound", 0.125) == pytest.approx(10.0 * math.sin(math.pi / 4) - 4.0)
    assert prof.swing_torque("prosthetic", 0.1) == pytest.approx(3.0)
    assert prof.swing_torque("sound", 0.0) == 0.0 and prof.swing_torque("sound", 0.6) == 0.0
    assert prof.peak_torque() == pytest.approx(max(abs(10 * math.sin(x) - 4 * math.sin(2 * x))
                                                   for x in math.pi * np.linspace(0, 1, 21)[1:-1]))


def test_positive_swing_torque_swings_the_swing_thigh_forward(sim):
    """Whichever leg swings, a positive profile value opens the swing thigh ahead of the
    stance thigh faster than with no torque."""
    model = sim.model
    legs = model.meta["legs"]
    cs = sim.cs
    theta = {name: cs.index(model.element(elems[0]).nodes[1], "theta") for name, elems in legs.items()}
    sim.reset(slope=math.radians(2.25))
    pm = PoincareMap(sim)
    start = sim.state.copy()
    stance = pm.stance_of(start)
    swing = next(n for n in legs if n != stance)
    rates = []
    for tau in (0.0, 20.0):
        prof = HipProfile({stance: np.array([tau]), swing: np.zeros(1)}, {stance: 0.4, swing: 0.4})
        sim.reset(start)
        i_hip = cs.param("hip.u")
        for _ in range(25):  # 50 ms, the torque set as powered_stride sets it
            s = sim.state
            u = prof.swing_torque(stance, s.t + 1e-3)
            p = s.p.copy()
            p[i_hip] = u if swing == swing_plus(sim) else -u
            s.p, s._g, s._aux = p, None, None
            sim.step()
        qd = cs.phi_jacobian(sim.state.z, sim.state.p) @ sim.state.zd
        rates.append(qd[theta[swing]] - qd[theta[stance]])
    # +x is forward; a thigh angle measured from the slope normal grows as the thigh swings forward
    assert rates[1] > rates[0] + 0.1, rates


def test_problem_needs_located_releases():
    plain = Simulator(compile_model(load_model("amputee_walker")), Settings(dt=2e-3))
    s = plain.reset(slope=math.radians(2.25))
    with pytest.raises(ValueError, match="locate_release"):
        PeriodicGaitProblem(plain, s, 0.0)


def test_committed_gait_is_periodic_and_its_work_pays_its_losses(sim):
    start, profile, summary = load_gait(sim, GAIT)
    pm = PoincareMap(sim)
    N, d = pm.chart(start)
    r = powered_stride(sim, pm, start, profile)
    residual = np.abs(pm.to_u(start, N, r.state)).max()
    # Newton on the start state stalls at 6e-5 for this gait (rad/s; the gaits on slopes
    # reach 1e-10): a stride that returns to a millionth of its velocities' scale
    assert residual < 1e-4, residual
    speed = r.length_m / r.time_s
    assert speed == pytest.approx(summary["speed_m_s"], rel=1e-6)
    assert profile.peak_torque() <= 60.0 + 1e-6
    assert min(r.clearance_m) > 0.0 and min(r.knee_margin_s) > 0.0 and r.scuffs == 0
    # Energy: W_actuator + m g L sin γ = losses + ΔE, to within the integrator's error,
    # which must shrink as the step halves (measured: 6.6 % of the losses at 2 ms, 2.4 %
    # at 1 ms; the losses move most, the stiff knee-stop transients' dissipation).
    mass = float(sim.cs.masses.reshape(-1, 3)[:, 0].sum())
    errors = []
    for dt in (2e-3, 1e-3):
        fine = Simulator(sim.cs, Settings(dt=dt, locate_release=True))
        s0 = fine.make_state(start.z, start.zd, start.p, start.active)
        rf = powered_stride(fine, PoincareMap(fine), s0, profile)
        dE = fine.total_energy(rf.steps[-1].state) - fine.total_energy(s0)
        gravity_work = mass * fine.model.gravity * rf.length_m * math.sin(math.radians(summary["slope_deg"]))
        assert rf.actuator_work_J > 0.5 * rf.losses_J  # a powered gait, not a passive one
        errors.append(abs(rf.actuator_work_J + gravity_work - rf.losses_J - dE) / rf.losses_J)
    assert errors[0] < 0.1 and errors[1] < 0.04 and errors[1] < errors[0] / 2, errors


def test_zero_torque_on_the_passive_slope_is_the_passive_cycle(sim):
    """The passive cycle (Newton shooting on the unpowered map) is a powered gait with
    zero torque: the powered stride of its state returns to it."""
    sim.reset(slope=math.radians(2.25))
    lc = find_limit_cycle(sim)
    pr = PeriodicGaitProblem(sim, lc.state, math.radians(2.25))
    w = pr.initial()
    r = pr.stride(w)
    assert r is not None and np.abs(pr.periodicity(w, r)).max() < 1e-6
    assert r.positive_work_J == 0.0
