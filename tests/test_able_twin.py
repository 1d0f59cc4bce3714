"""The able-bodied twin (able_walker_muscle) and its reflex walk (control/reflex_walk.py).

- both legs' muscle paths against Thatte & Geyer's Link formulas at random poses (the
  joint angles read off the segments' angles, not off the model's own sensors);
- the body: 75 kg, the trunk walker's person, both legs alike;
- the mid-stance walking start against its definition: the hip moves at the speed, the
  stance foot stands still, the trunk does not turn;
- the reflex person's laws on both legs, with the knee's and the ankle's delays on the left;
- the tuned twin's gains walk from a start they were not tuned on (slow).
"""

from __future__ import annotations

import json
import math
import types
from pathlib import Path

import numpy as np
import pytest

from amputee_gym.control.reflex import DELAYS_S, ReflexController
from reflex_signals import outputs_sensing
from amputee_gym.control.reflex_walk import ReflexWalk, pendulum_start
from amputee_gym.model.loader import load_model

from thatte_geyer import PATHS, UNITS, path_length

ROOT = Path(__file__).resolve().parents[1]
#: the trunk walker against Geyer & Herr's body: leg 0.85925 m against 1.0 m
LAMBDA = 0.85925
#: the foot's angle against the shank standing flat under a vertical shank [rad]
FOOT_THETA = 1.133297
#: each leg's nodes carrying its thigh's, shank's and foot's angles
NODES = {"right": ("st", "ss", "fc"), "left": ("lst", "lss", "lfc")}


@pytest.fixture(scope="module")
def walk():
    return ReflexWalk("able_walker_muscle")


def _angles(cs, q, leg: str) -> dict:
    """Thatte & Geyer's angles [rad]: the ankle's plantarflexion, the knee's flexion, the
    hip's extension, from the segments' angles (counter-clockwise positive)."""
    th = {k: float(q[cs.index(n, "theta")]) for k, n in zip(("thigh", "shank", "foot"), NODES[leg])}
    trunk = float(q[cs.index("hc", "theta")])
    return {"ankle": FOOT_THETA - (th["foot"] - th["shank"]), "knee": th["thigh"] - th["shank"],
            "hip": trunk - th["thigh"]}


def test_both_legs_paths_are_thatte_and_geyers_at_random_poses(walk):
    cs = walk.cs
    s = pendulum_start(walk, 1.1, noise=0.0)
    rng = np.random.default_rng(3)
    for _ in range(20):
        z = s.z + rng.uniform(-0.5, 0.5, s.z.shape)
        aux = cs.aux(z, s.zd, s.p)
        for leg in NODES:
            T = _angles(cs, aux["q"], leg)
            for unit, path in PATHS.items():
                _, l_opt, l_slack = UNITS[unit]
                length = path_length(l_opt, l_slack, path, T)
                assert cs.output(aux, f"{unit}_{leg}.length") == pytest.approx(LAMBDA * length, abs=2e-6), (unit, leg)


def test_the_twin_is_the_trunk_walkers_person_on_two_intact_legs():
    m = load_model("able_walker_muscle")
    assert m.total_mass == pytest.approx(75.0, abs=1e-9)  # Winter's 75 kg person, no prosthesis
    amputee = {el.name: el for el in load_model("amputee_walker_muscle").elements}
    for el in m.elements:
        if el.name.endswith(("_right", "_left")):
            twin_of = amputee[el.name.replace("_right", "_sound").replace("_left", "_sound")]
            params = {k: getattr(el, k) for k in el.PARAMS}
            assert params == {k: getattr(twin_of, k) for k in twin_of.PARAMS}, el.name
    assert not any(el.TYPE in ("O", "S", "K") for el in m.elements)  # no hydraulic, spring or prosthetic foot


def test_the_model_file_is_its_builders():
    import importlib.util

    spec = importlib.util.spec_from_file_location("build", ROOT / "scripts" / "build_able_walker_muscle.py")
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    assert build.build_text() == (ROOT / "amputee_gym" / "models" / "able_walker_muscle.yaml").read_text()


def test_the_walking_start_moves_the_hip_at_the_speed_about_a_still_stance_foot(walk):
    cs = walk.cs
    s = pendulum_start(walk, 1.2, noise=0.0)
    qd = cs.phi_jacobian(s.z, s.p) @ s.zd
    q = cs.positions(s.z, s.p)
    assert qd[cs.index("hb", "x")] == pytest.approx(1.2, rel=1e-6)
    assert qd[cs.index("hb", "y")] == pytest.approx(0.0, abs=1e-6)  # the vertical stance leg: no sinking
    for n in ("fa", "fc", "fb", "fh"):  # the right foot stands still
        assert np.abs([qd[cs.index(n, c)] for c in ("x", "y")]).max() < 1e-6, n
    assert qd[cs.index("hc", "theta")] == pytest.approx(0.0, abs=1e-6)
    assert -float(q[cs.index("hc", "theta")]) == pytest.approx(math.radians(6.0), abs=1e-9)  # its lean
    assert _angles(cs, q, "left")["knee"] == pytest.approx(math.radians(50.0), abs=1e-9)
    speeds = [pendulum_start(walk, 1.2, seed=k).zd for k in range(2)]
    assert not np.array_equal(*speeds)  # the seeds' starts differ


def test_the_walking_start_refuses_a_body_that_is_not_the_twin():
    with pytest.raises(ValueError, match=r"model 'amputee_walker_muscle' lacks the twin's \['foot_left'"):
        pendulum_start(ReflexWalk("amputee_walker_muscle"), 1.1)


def test_both_legs_get_the_full_laws(walk):
    ctrl = walk.sim.neural
    assert ctrl.full == {"right": True, "left": True}
    assert len(ctrl.muscles) == 14


@pytest.mark.parametrize("signal, muscle, level", [("F_vas_left", ("left", "vas"), "knee"),
                                                   ("F_sol_left", ("left", "sol"), "ankle"),
                                                   ("F_glu_right", ("right", "glu"), "hip")])
@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "python"])
def test_a_step_in_a_left_or_right_muscles_force_reaches_its_reflex_after_the_levels_delay(walk, signal, muscle,
                                                                                           level, compiled):
    """As on the amputee (tests/test_reflex_person.py): the left leg in stance, the right in
    swing; the excitation's step follows the force's by the level's delay."""
    ctrl = ReflexController(walk.model, walk.cs, compiled=compiled)
    S = ctrl.index
    base = np.zeros(len(S))
    base[S["load_left"]], base[S["x_left"]], base[S["x_right"]] = 1.0, 0.0, 0.3
    for name in S:
        if name.startswith("l_"):
            base[S[name]] = 0.5  # below every length offset
    s = types.SimpleNamespace(t=0.0, p=walk.sim.state.p.copy() if walk.sim.state is not None
                              else walk.cs.default_params(None), neural=None, clear_cache=lambda: None)
    times, sensed, excited, t = [], [], [], 0.0
    while t < 0.2:
        x = base.copy()
        x[S[signal]] = 0.6 if t >= 0.1003 else 0.2
        s.t = t
        ctrl.advance(s, outputs_sensing(ctrl, x, s.p))
        times.append(t)
        sensed.append(x[S[signal]])
        excited.append(s.p[ctrl.i_u[muscle]])
        t += 0.002
    times, sensed, excited = np.array(times), np.array(sensed), np.array(excited)

    def crossing(y):
        half = 0.5 * (y[0] + y[-1])
        k = int(np.argmax(y >= half))
        return times[k - 1] + (half - y[k - 1]) * (times[k] - times[k - 1]) / (y[k] - y[k - 1])
    assert excited[-1] > excited[0]
    assert crossing(excited) - crossing(sensed) == pytest.approx(DELAYS_S[level], abs=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("node", ["0.8", "1.1", "1.3"])
def test_the_tuned_twin_walks_from_starts_it_was_not_tuned_on(walk, node):
    """The committed gains of each speed node (configs/reflex/able_<node>.json,
    experiments/tune_reflex.py --body able) walk 10 s from two seeded starts the search never
    saw, within 0.1 m/s of the node (docs/results.md §19: 20 of 20 held out at each)."""
    entry = json.loads((ROOT / "configs" / "reflex" / f"able_{node}.json").read_text())
    v = float(node)
    assert entry["speed_m_s"] == v
    for seed in (100, 101):
        r = walk.run(pendulum_start(walk, v, seed=seed), 10.0, entry["gains"])
        assert not r.fell, (seed, r)
        assert abs(r.speed_m_s - v) < 0.1, (seed, r)
