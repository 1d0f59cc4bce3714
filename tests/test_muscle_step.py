"""The compiled muscles' step (muscle/muscle_step.c through solver/muscles.py) against the
Python reference step (MuscleTendonUnit.step and Umberger2010.rates), which the OpenSim
oracle checks (tests/test_muscle_opensim.py).

The activation's exact step is the same operations in both, so it agrees bit for bit. The
fibre's backward-Euler step is a root of the same residual, solved by Brent's method in
both (SciPy's brentq in Python, muscle_step.c's own in C) to a tolerance of 1e-14 in the
normalised velocity: their iterates differ in the last bits, so the fibre lengths agree to
within that tolerance (times h v_max l_opt, under 1e-15 m), not bit for bit, and the
metabolic energy, a function of them, to 1e-12."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from amputee_gym.control.reflex_walk import ReflexWalk, pendulum_start
from amputee_gym.muscle import MuscleTendonUnit
from amputee_gym.muscle.activation import FirstOrderActivation
from amputee_gym.muscle.curves import GeyerHerr2010
from amputee_gym.solver.muscles import Muscles, compiled_form

ROOT = Path(__file__).resolve().parents[1]


class _State:
    """The part of a simulator state the muscles' step reads and writes."""

    def __init__(self, p):
        self.p = p

    def clear_cache(self):
        pass


@pytest.fixture(scope="module")
def walk():
    w = ReflexWalk("able_walker_muscle")
    w.sim.reset(pendulum_start(w, 1.1, 0))
    return w


def _pair(walk):
    elements = [el for el in walk.model.elements if el.MUSCLE]
    return Muscles(walk.cs, elements), Muscles(walk.cs, elements, compiled=False)


def test_the_shipped_muscle_walkers_step_compiled(walk):
    c, py = _pair(walk)
    assert c.compiled and not py.compiled and len(c.items) == 14


def test_only_units_of_geyers_curves_first_order_activation_compliant_damped_tendon_compile():
    gh = dict(max_isometric_force=1000.0, optimal_fiber_length=0.1, tendon_slack_length=0.2,
              curves=GeyerHerr2010(), activation=FirstOrderActivation())
    assert compiled_form(MuscleTendonUnit(**gh, fiber_damping=0.01))
    assert not compiled_form(MuscleTendonUnit(**gh, fiber_damping=0.0))
    assert not compiled_form(MuscleTendonUnit(**gh, fiber_damping=0.01, rigid_tendon=True))
    assert not compiled_form(MuscleTendonUnit(max_isometric_force=1000.0, optimal_fiber_length=0.1,
                                              tendon_slack_length=0.2, fiber_damping=0.01))  # De Groote's curves


@pytest.mark.parametrize("h", [1e-4, 2e-3, 5e-3])
def test_random_states_step_as_the_python_reference(walk, h):
    c, py = _pair(walk)
    rng = np.random.default_rng(7)
    s0 = walk.sim.state
    aux0 = walk.sim.aux()
    raw0 = np.array(aux0["raw"], dtype=float)
    worst_l = worst_e = 0.0
    for _ in range(200):
        p = np.array(s0.p, dtype=float)
        raw = raw0.copy()
        for m in c.items:  # each unit: its length ±5 %, its speed up to ±1 m/s, a fibre off balance
            raw[m.a_length] *= 1.0 + 0.05 * rng.uniform(-1, 1)
            raw[m.a_speed] = rng.uniform(-1.0, 1.0)
            p[m.i_u], p[m.i_a] = rng.uniform(0.0, 1.0), rng.uniform(0.01, 1.0)
            p[m.i_l] *= 1.0 + 0.1 * rng.uniform(-1, 1)  # the start's balanced fibre, moved
        sc, sp = _State(p.copy()), _State(p.copy())
        ec = c.advance(sc, h, {"raw": raw})
        ep = py.advance(sp, h, {"raw": raw})
        assert np.array_equal(sc.p[c._i_a], sp.p[c._i_a])  # the activation: the same operations
        scale = np.array([h * m.unit.max_fiber_velocity for m in c.items])
        worst_l = max(worst_l, float(np.max(np.abs(sc.p[c._i_l] - sp.p[c._i_l]) / scale)))
        worst_e = max(worst_e, abs(ec - ep) / abs(ep))
        others = np.ones(len(p), dtype=bool)
        others[np.r_[c._i_a, c._i_l]] = False
        assert np.array_equal(sc.p[others], sp.p[others])  # nothing else is written
    assert worst_l <= 1e-13  # in normalised velocity: the root's tolerance, 1e-14, and rounding
    assert worst_e <= 1e-12


def test_a_walk_of_the_twin_follows_the_python_steps_trajectory(walk):
    g = json.loads((ROOT / "configs" / "reflex" / "able_1.1.json").read_text())["gains"]
    start = pendulum_start(walk, 1.1, 1000)
    ends = []
    for compiled in (True, False):
        walk.sim.muscles.compiled = compiled
        r = walk.run(start, 1.0, g)
        ends.append((r, walk.sim.state.z.copy(), walk.sim.state.p.copy()))
    walk.sim.muscles.compiled = True
    (rc, zc, pc), (rp, zp, pp) = ends
    assert not rc.fell and not rp.fell
    assert np.max(np.abs(zc - zp)) < 1e-9 and np.max(np.abs(pc - pp)) < 1e-9
    assert rc.metabolic_J == pytest.approx(rp.metabolic_J, rel=1e-10)


def test_a_unit_with_no_room_for_its_fibre_is_named_as_the_python_step_names_it(walk):
    c, py = _pair(walk)
    raw = np.array(walk.sim.aux()["raw"], dtype=float)
    m = c.items[3]
    raw[m.a_length] = 0.4 * m.unit.tendon_slack_length  # shorter than half the tendon's slack length
    messages = []
    for muscles in (c, py):
        with pytest.raises(ValueError, match=f"muscle {m.name!r}") as exc:
            muscles.advance(_State(np.array(walk.sim.state.p, dtype=float)), 2e-3, {"raw": raw})
        messages.append(str(exc.value))
    assert messages[0] == messages[1] and "leaves the fibre no room" in messages[0]


def test_an_excitation_outside_0_1_is_refused_by_name(walk):
    c, _ = _pair(walk)
    p = np.array(walk.sim.state.p, dtype=float)
    p[c.items[0].i_u] = 1.5
    with pytest.raises(ValueError, match=rf"muscle {c.items[0].name!r}.*excitation u = 1.5"):
        c.advance(_State(p), 2e-3, walk.sim.aux())
    for h in (-1e-3, float("nan")):
        with pytest.raises(ValueError, match="h = "):
            c.advance(_State(np.array(walk.sim.state.p, dtype=float)), h, walk.sim.aux())


def test_a_substep_of_no_length_leaves_the_muscles_as_they_are(walk):
    # an event located at a substep's start leaves a substep of 0 s: the muscles' step must
    # take it as no step at all (a refusal would end the episode as a solver failure)
    for muscles in _pair(walk):
        p = np.array(walk.sim.state.p, dtype=float)
        s = _State(p.copy())
        assert muscles.advance(s, 0.0, walk.sim.aux()) == 0.0
        assert np.array_equal(s.p, p)


def test_the_metabolic_options_are_read_each_step_as_the_python_step_reads_them(walk):
    from dataclasses import replace

    c, py = _pair(walk)
    for muscles in (c, py):
        muscles.metabolics = replace(muscles.metabolics, include_negative_mechanical_work=False, aerobic_factor=1.2)
    s = walk.sim.state
    ec = c.advance(_State(np.array(s.p, dtype=float)), 2e-3, walk.sim.aux())
    ep = py.advance(_State(np.array(s.p, dtype=float)), 2e-3, walk.sim.aux())
    e0 = _pair(walk)[0].advance(_State(np.array(s.p, dtype=float)), 2e-3, walk.sim.aux())
    assert ec == pytest.approx(ep, rel=1e-12) and abs(ec - e0) > 1e-6 * abs(e0)


def test_the_compiled_step_is_refused_where_it_does_not_take_the_units():
    from amputee_gym.model import model_from_dict
    from amputee_gym.solver.simulator import Simulator

    sys.path.insert(0, str(ROOT / "tests"))
    from test_muscle_element import rig

    sim = Simulator(model_from_dict(rig({"rigid_tendon": 1})))
    assert not sim.muscles.compilable and not sim.muscles.compiled
    with pytest.raises(ValueError, match="compiled_form"):
        sim.muscles.compiled = True


def test_a_state_of_float32_parameters_steps_as_its_float64_copy(walk):
    """The compiled step reads and writes doubles: parameters restored as float32 (rounded)
    step as their float64 copy does, and come back as float64."""
    compiled = _pair(walk)[0]
    p32 = np.array(walk.sim.state.p, dtype=np.float32)
    s32, s64 = _State(p32), _State(p32.astype(np.float64))
    e32 = compiled.advance(s32, 2e-3, walk.sim.aux())
    e64 = compiled.advance(s64, 2e-3, walk.sim.aux())
    assert s32.p.dtype == np.float64 and np.array_equal(s32.p, s64.p) and e32 == e64
