"""The reflex person's compiled step (``control/reflex_step.c``) against its Python reference
(``ReflexController`` with ``compiled=False``): the same operations in the same order, so a
walk is the same bit for bit, in its states, its excitations and its controller's state."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from amputee_gym.control.reflex import _GAIN_ORDER, ReflexGains
from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

ROOT = Path(__file__).resolve().parents[1]
AMPUTEE = json.loads((ROOT / "configs" / "reflex" / "amputee_1.1.json").read_text())


def test_the_compiled_steps_gain_order_is_the_gains_fields():
    text = (ROOT / "amputee_gym" / "control" / "reflex_step.c").read_text()
    enum = re.search(r"enum \{ (RG_G_SOL.*?), RG_N \};", text, re.S).group(1)
    assert [e.strip() for e in enum.split(",")] == ["RG_" + n.upper() for n in _GAIN_ORDER]
    assert _GAIN_ORDER == ReflexGains.names()  # the order the layout fills the gains in


def _pair(**kwargs):
    envs = [AmputeeWalkTrunkEnv(model="amputee_walker_muscle", gait_samples=False, person="reflex",
                                reflex_gains=AMPUTEE["gains"], **kwargs) for _ in range(2)]
    assert envs[0].sim.neural.compiled
    envs[1].sim.neural.compiled = False
    return envs


def _same(a, b) -> bool:
    sa, sb = a.sim.state, b.sim.state
    return (np.array_equal(sa.z, sb.z) and np.array_equal(sa.zd, sb.zd) and np.array_equal(sa.p, sb.p)
            and np.array_equal(sa.neural, sb.neural))


@pytest.mark.parametrize("seed", [3, 1004])
def test_a_walk_from_the_walking_start_is_the_python_controllers_bit_for_bit(seed):
    a, b = _pair(action_mode="damping", start="walking", target_speed_m_s=1.1)
    act = np.asarray(AMPUTEE["damping_action"], dtype=np.float32)
    a.reset(seed=seed), b.reset(seed=seed)
    for k in range(100):  # 2 s: strides of both legs, their stance and swing laws, double support
        ta, tb = a.step(act)[2], b.step(act)[2]
        assert _same(a, b), (seed, k)
        assert ta == tb
        if ta:
            break
    assert a.sim.state.t > 1.9


def test_a_residual_on_the_reflexes_is_the_python_controllers_bit_for_bit():
    """The ``excitations_residual`` mode adds each action's reach to a law before the clip,
    from the control step's first solver step (the controller's ``excite``)."""
    a, b = _pair(action_mode="excitations_residual", start="walking", target_speed_m_s=1.1)
    rng = np.random.default_rng(0)
    a.reset(seed=5), b.reset(seed=5)
    for k in range(60):
        act = rng.uniform(-1, 1, a.action_space.shape).astype(np.float32)
        ta, tb = a.step(act)[2], b.step(act)[2]
        assert _same(a, b), k
        if ta or tb:
            assert ta == tb
            break
    assert any(v != 0.0 for v in a.sim.neural.residual.values())


def test_a_state_saved_under_the_compiled_step_continues_under_the_python_one_bit_for_bit():
    a, b = _pair(action_mode="damping", start="walking", target_speed_m_s=1.1)
    act = np.asarray(AMPUTEE["damping_action"], dtype=np.float32)
    a.reset(seed=7)
    for _ in range(20):
        a.step(act)
    b.reset(seed=0)
    b.set_state(a.get_state())
    for k in range(20):
        a.step(act), b.step(act)
        assert _same(a, b), k


def test_the_twins_walk_is_the_python_controllers_bit_for_bit():
    from amputee_gym.control.reflex_walk import ReflexWalk, pendulum_start

    twin = json.loads((ROOT / "configs" / "reflex" / "able_1.1.json").read_text())
    walks = [ReflexWalk("able_walker_muscle") for _ in range(2)]
    walks[1].sim.neural.compiled = False
    runs = [w.run(pendulum_start(w, 1.1, 1000), 1.5, twin["gains"]) for w in walks]
    assert runs[0].distance_m == runs[1].distance_m and runs[0].metabolic_J == runs[1].metabolic_J
    assert np.array_equal(walks[0].sim.state.z, walks[1].sim.state.z)
    assert np.array_equal(walks[0].sim.state.neural, walks[1].sim.state.neural)
    assert runs[0].distance_m > 1.2


def test_a_new_episodes_body_weight_reaches_the_compiled_loads():
    """Each episode draws the body (``randomize``): the legs' loads are per its weight, in the
    compiled step as in the Python one, over two episodes of different weights."""
    a, b = _pair(action_mode="damping", start="walking", target_speed_m_s=1.1,
                 randomize={"body_mass_kg": [65.0, 90.0]})
    act = np.asarray(AMPUTEE["damping_action"], dtype=np.float32)
    weights = []
    for seed in (11, 12):
        a.reset(seed=seed), b.reset(seed=seed)
        weights.append(a.sim.neural.body_weight_N)
        for k in range(25):
            a.step(act), b.step(act)
            assert _same(a, b), (seed, k)
    assert abs(weights[0] - weights[1]) > 5.0


def test_a_restored_state_of_float32_arrays_steps_as_its_float64_copy():
    """The compiled step reads the state's arrays as doubles: a state whose ``p`` and
    ``neural`` were cast to float32 (and so rounded) steps as their float64 copies do."""
    a, b = _pair(action_mode="damping", start="walking", target_speed_m_s=1.1)
    act = np.asarray(AMPUTEE["damping_action"], dtype=np.float32)
    a.reset(seed=2)
    for _ in range(10):
        a.step(act)
    s32 = a.sim.state.copy()
    s32.p, s32.neural = s32.p.astype(np.float32), s32.neural.astype(np.float32)
    s64 = s32.copy()
    s64.p, s64.neural = s32.p.astype(np.float64), s32.neural.astype(np.float64)
    ctl = a.sim.neural
    aux = a.sim.cs.aux(s32.z, s32.zd, s32.p.astype(np.float64))
    ctl.advance(s32, aux), ctl.advance(s64, aux)
    assert s32.p.dtype == np.float64 and np.array_equal(s32.p, s64.p) and np.array_equal(s32.neural, s64.neural)
