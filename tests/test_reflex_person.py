"""The reflex person (control/reflex.py): its neural delays, its state in the simulator's
state, and the env's refusals. The delays are Geyer & Herr's (2010) one-way delays (Thatte
& Geyer's ControlParams.m: 5, 10 and 20 ms at hip, knee and ankle)."""

from __future__ import annotations

import types

import numpy as np
import pytest

from amputee_gym.control.reflex import DELAYS_S, DelayLine, ReflexController, ReflexGains, gains_between
from reflex_signals import outputs_sensing


@pytest.fixture(scope="module")
def env():
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    e = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping")
    e.reset(seed=0)
    return e


def _crossing(t: np.ndarray, y: np.ndarray) -> float:
    """The time [s] where the piecewise-linear y(t) first passes halfway between its first
    and last values."""
    half = 0.5 * (y[0] + y[-1])
    k = int(np.argmax((y - half) * np.sign(y[-1] - y[0]) >= 0))
    return float(t[k - 1] + (half - y[k - 1]) * (t[k] - t[k - 1]) / (y[k] - y[k - 1]))


def _measured_delay(env, base: np.ndarray, signal: str, muscle: tuple[str, str], dt: float, t0: float,
                    t_end: float, t_from: float = 0.0, compiled: bool = True) -> tuple[float, bool]:
    """Drive a fresh controller's sensing with ``base`` and ``signal`` stepping from 0.2 to
    0.6 at ``t0`` [s], at solver steps of ``dt`` [s] summed as the simulator sums them; the
    delay [s] from the sensed step's halfway time to ``muscle``'s excitation's (both
    linear between the samples from ``t_from``), and whether the excitation rose; by the
    compiled step or the Python one."""
    ctrl = ReflexController(env.model, env.cs, compiled=compiled)
    S = ctrl.index
    s = types.SimpleNamespace(t=0.0, p=env.sim.state.p.copy(), neural=None, clear_cache=lambda: None)
    t, times, sensed, excited = 0.0, [], [], []
    while t < t_end:
        x = base.copy()
        x[S[signal]] = 0.6 if t >= t0 else 0.2
        s.t = t
        ctrl.advance(s, outputs_sensing(ctrl, x, s.p))
        if t >= t_from:
            times.append(t)
            sensed.append(x[S[signal]])
            excited.append(s.p[ctrl.i_u[muscle]])
        t += dt
    times = np.array(times)
    return _crossing(times, np.array(excited)) - _crossing(times, np.array(sensed)), excited[-1] > excited[0]


@pytest.mark.parametrize("dt, tolerance", [(0.0005, 1e-4), (0.001, 1e-4), (0.002, 1e-4), (0.0013, 2e-4)])
@pytest.mark.parametrize("signal, muscle, level", [("F_glu_prosthetic", ("prosthetic", "glu"), "hip"),
                                                   ("F_vas_sound", ("sound", "vas"), "knee"),
                                                   ("F_sol_sound", ("sound", "sol"), "ankle")])
@pytest.mark.parametrize("compiled", [True, False], ids=["compiled", "python"])
def test_a_step_in_a_muscles_force_reaches_its_reflex_after_the_levels_delay(env, dt, tolerance, signal, muscle,
                                                                             level, compiled):
    """The force of GLU (in swing: its force feedback), VAS and SOL (in stance) steps up
    between two solver steps; the excitation's step follows 5, 10 and 20 ms later (both
    steps' halfway times, linear between samples): to 0.1 ms at steps of 0.5, 1 and 2 ms
    (the model's), to 0.2 ms at 1.3 ms, whose samples of the excitation miss the delayed
    step's middle by up to a tenth of a step."""
    S = env.sim.neural.index
    base = np.zeros(len(S))
    base[S["load_sound"]], base[S["load_prosthetic"]] = 1.0, 0.0  # sound stance, prosthetic swing
    base[S["x_sound"]], base[S["x_prosthetic"]] = 0.0, 0.3
    for name in ("l_ta_sound", "l_hfl_sound", "l_ham_sound", "l_hfl_prosthetic", "l_ham_prosthetic"):
        base[S[name]] = 0.5  # below every length offset
    delay, rises = _measured_delay(env, base, signal, muscle, dt, t0=0.1003, t_end=0.2, compiled=compiled)
    assert rises
    assert delay == pytest.approx(DELAYS_S[level], abs=tolerance)


def test_the_delay_line_interpolates_between_its_samples_and_holds_its_ends():
    line = DelayLine(2, capacity=8)
    a = line.start(0.0, np.array([0.0, 10.0]))
    for t in (0.001, 0.002, 0.003):
        a = line.push(a, t, np.array([t * 1000, 10.0 - t * 1000]))
    cols = np.array([0, 1])
    assert line.at(a, 0.0015, cols) == pytest.approx([1.5, 8.5])
    assert line.at(a, -1.0, cols) == pytest.approx([0.0, 10.0])  # before the line: its oldest sample
    assert line.at(a, 5.0, cols) == pytest.approx([3.0, 7.0])
    assert line.push(a, 0.0031, np.array([99.0, 99.0])) is a  # closer than the spacing: not kept
    for k in range(20):  # a full ring keeps the newest samples
        a = line.push(a, 0.004 + 0.001 * k, np.array([k, k]))
    assert line.at(a, 0.004 + 0.001 * 19, cols) == pytest.approx([19, 19])
    assert int(a[0]) == 8


def test_a_restored_episode_continues_bit_for_bit(env):
    """The delay line and the phases are the simulator state's: a state saved mid-episode
    and restored gives the same observations and excitations."""
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    env.reset(seed=3)
    for _ in range(20):
        env.step(a)
    saved = env.get_state()
    first = [env.step(a)[0] for _ in range(15)]
    p_first = env.sim.state.p.copy()
    env.set_state(saved)
    again = [env.step(a)[0] for _ in range(15)]
    assert all(np.array_equal(x, y) for x, y in zip(first, again))
    assert np.array_equal(p_first, env.sim.state.p)
    assert saved.sim.neural is not None and len(saved.sim.neural) == env.sim.neural.size


def test_a_state_file_keeps_the_controllers_state_and_continues_from_it(env, tmp_path):
    from amputee_gym.solver.state import State

    a = np.zeros(env.action_space.shape, dtype=np.float32)
    env.reset(seed=1)
    for _ in range(10):
        env.step(a)
    s = env.sim.get_state()
    assert s.neural is not None and int(s.neural[0]) > 1
    s.save(tmp_path / "s.npz")
    ahead = [env.step(a)[0] for _ in range(5)]
    env.sim.set_state(State.load(tmp_path / "s.npz"))
    assert np.array_equal(env.sim.state.neural, s.neural)
    assert all(np.array_equal(x, env.step(a)[0]) for x in ahead)


def test_the_delay_holds_late_in_an_episode_at_the_closest_spacing(env):
    """At 0.5 ms steps, the delay line's spacing, every step is kept (times summed step by
    step fall short of the spacing by rounding), so the 20 ms delay holds seconds in."""
    S = env.sim.neural.index
    base = np.zeros(len(S))
    base[S["load_sound"]] = 1.0
    delay, _ = _measured_delay(env, base, "F_sol_sound", ("sound", "sol"), 0.0005, t0=4.50013, t_end=4.6, t_from=4.4)
    assert delay == pytest.approx(DELAYS_S["ankle"], abs=1e-4)


@pytest.mark.parametrize("change, fragment", [
    (lambda a: a[:-1], "its reflex controller's state (neural) is not one"),
    (lambda a: np.where(np.arange(a.size) == 5, np.nan, a), "is not one this env's reflex person writes"),
    (lambda a: np.concatenate([[0.0], a[1:]]), "is not one this env's reflex person writes"),
    (lambda a: np.concatenate([[a[0], 99.0], a[2:]]), "is not one this env's reflex person writes"),
])
def test_a_restored_controller_state_that_it_did_not_write_is_refused(env, change, fragment):
    import dataclasses

    env.reset(seed=2)
    for _ in range(5):
        env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    state = env.get_state()
    bad = dataclasses.replace(state, sim=dataclasses.replace(state.sim, neural=change(state.sim.neural)))
    with pytest.raises(ValueError) as e:
        env.set_state(bad)
    assert fragment in str(e.value)
    env.set_state(state)  # the unchanged state is taken


def test_a_state_made_under_the_default_person_fits_an_env_that_names_it():
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    a = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping")
    b = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", person="reflex",
                            reflex_gains=ReflexGains().as_dict())
    a.reset(seed=0)
    b.reset(seed=0)
    b.set_state(a.get_state())
    c = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", reflex_gains={"G_sol": 1.0})
    c.reset(seed=0)
    with pytest.raises(ValueError, match="made under reflex_gains="):
        c.set_state(a.get_state())


def test_the_legs_loads_are_per_the_episodes_weight(env):
    env.reset(seed=0)
    assert env.sim.neural.body_weight_N == pytest.approx(env.draws.weight_N)


def test_the_reflexes_write_every_muscles_excitation_each_step(env):
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape, dtype=np.float32))
    p = env.sim.state.p
    ctrl = env.sim.neural
    u = [p[ctrl.i_u[k]] for k in ctrl.muscles]
    assert len(u) == 10
    assert all(0.01 <= v <= 1.0 for v in u)
    assert p[ctrl.i_u[("sound", "sol")]] > 0.01  # standing on the sound foot: SOL's force feedback


@pytest.mark.parametrize("kwargs, fragment", [
    ({"model": "amputee_walker_muscle", "action_mode": "damping", "person": "simbicon"},
     "person='simbicon' needs the torque walker"),
    ({"action_mode": "damping", "person": "reflex"}, "person='reflex' needs a muscle walker"),
    ({"action_mode": "body", "person": "reflex"}, "person='reflex' walks in the modes"),
    ({"action_mode": "damping", "person": "nobody"}, "person='nobody'; valid: ('simbicon', 'reflex')"),
    ({"model": "amputee_walker_muscle", "action_mode": "damping", "reflex_gains": {"G_nope": 1.0}},
     "reflex gains: unknown ['G_nope']"),
    ({"model": "amputee_walker_muscle", "action_mode": "damping", "reflex_gains": {"G_sol": float("nan")}},
     "reflex gain G_sol = nan: give a finite number"),
    ({"model": "amputee_walker_muscle", "action_mode": "damping", "reflex_gains": {"G_sol": 10 ** 400}},
     "reflex gain G_sol = "),
    ({"model": "amputee_walker_muscle", "action_mode": "damping", "reflex_gains": {"G_sol": 1e9}},
     "of magnitude at most 10000"),
    ({"model": "amputee_walker_muscle", "action_mode": "damping", "reflex_gains": [1, 2]},
     "reflex_gains=[1, 2]: give a mapping"),
    ({"action_mode": "damping", "reflex_gains": {"G_sol": 1.0}}, "reflex_gains applies to person='reflex' only"),
    ({"model": "amputee_walker_muscle", "action_mode": "body"}, "is driven by its muscles"),
])
def test_a_person_that_does_not_fit_the_env_is_refused_naming_it(kwargs, fragment):
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    with pytest.raises(ValueError) as e:
        AmputeeWalkTrunkEnv(**kwargs)
    assert fragment in str(e.value), str(e.value)


def test_a_zero_residual_walks_as_the_damping_mode_bit_for_bit():
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    a = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="excitations_residual+damping")
    b = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping")
    a.reset(seed=4)
    b.reset(seed=4)
    act = np.zeros(a.action_space.shape, dtype=np.float32)
    act[-2:] = (0.4, -0.6)
    for _ in range(10):
        a.step(act)
        b.step(act[-2:])
    assert np.array_equal(a.sim.state.z, b.sim.state.z) and np.array_equal(a.sim.state.p, b.sim.state.p)


def test_a_residual_adds_its_reach_to_a_law_before_the_clip():
    """A residual entry of a on a muscle adds a · residual_fraction to its law's
    excitation; the sum is clipped to [0.01, 1]."""
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    r = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="excitations_residual",
                            residual_fraction=0.1)
    ctrl = ReflexController(r.model, r.cs)
    d = {name: 0.0 for name in ctrl.index}
    d.update(load_sound=1.0, F_sol_sound=0.5, l_ta_sound=0.5, l_hfl_sound=0.5, l_ham_sound=0.5,
             l_hfl_prosthetic=0.5, l_ham_prosthetic=0.5)
    stance, takeoff = {"sound": True, "prosthetic": False}, {"sound": 0.0, "prosthetic": 0.0}
    plain = ctrl.laws(d, stance, takeoff)
    a = np.zeros(r.action_space.shape)
    names = r.actions.names
    a[names.index("residual.sol_sound")], a[names.index("residual.ta_sound")] = 1.0, -1.0
    r.actions.apply(a.tolist(), r.sim.state.p if r.sim.state is not None else r.cs.default_params(None))
    ctrl.residual = r._residual.residual
    with_residual = ctrl.laws(d, stance, takeoff)
    assert with_residual[("sound", "sol")] == pytest.approx(plain[("sound", "sol")] + 0.1)  # 0.61 + 0.1
    assert with_residual[("sound", "ta")] == 0.01  # the law's 0.01 less 0.1, clipped
    assert all(with_residual[k] == plain[k] for k in plain if k not in (("sound", "sol"), ("sound", "ta")))


def _residual_env(**kw):
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    return AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="excitations_residual", **kw)


def _with(env, entry: str, value: float) -> np.ndarray:
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    a[env.actions.names.index(entry)] = value
    return a


def test_a_residual_acts_from_the_control_steps_first_solver_step():
    """One solver step per control step: a residual of +1 or -1 on SOL gives different SOL
    activations after that one step (a residual read only at the step's end would not)."""
    acts = []
    for value in (1.0, -1.0):
        env = _residual_env(control_dt=0.002, sim_dt=0.002)
        env.reset(seed=2)
        for _ in range(20):
            env.step(np.zeros(env.action_space.shape, dtype=np.float32))
        env.step(_with(env, "residual.sol_sound", value))
        acts.append(env.sim.state.p[env.cs.param("sol_sound.activation")])
    assert acts[0] > acts[1]


def test_a_residual_leaves_no_trace_in_a_reset_or_a_restore():
    env, fresh = _residual_env(), _residual_env()
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    env.reset(seed=5)
    saved = env.get_state()
    first = [env.step(_with(env, "residual.vas_sound", 0.7))[0] for _ in range(5)]
    env.set_state(saved)
    for _ in range(3):
        env.step(_with(env, "residual.glu_residual", -1.0))
    env.set_state(saved)
    assert all(np.array_equal(x, env.step(_with(env, "residual.vas_sound", 0.7))[0]) for x in first)
    env.reset(seed=7)
    fresh.reset(seed=7)
    for _ in range(5):
        env.step(zero)
        fresh.step(zero)
    assert np.array_equal(env.sim.state.z, fresh.sim.state.z) and np.array_equal(env.sim.state.p, fresh.sim.state.p)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"model": "amputee_walker_muscle", "action_mode": "excitations_residual", "residual_fraction": {"sol": 0.2}},
     "in action_mode='excitations_residual' give one number in (0, 1]"),
    ({"model": "amputee_walker_muscle", "action_mode": "excitations_residual", "residual_fraction": 1.5},
     "must be a number in (0, 1]"),
    ({"model": "amputee_walker_muscle", "action_mode": "excitations", "residual_fraction": 0.2},
     "applies to action_mode='body_residual' and the"),
    ({"action_mode": "excitations_residual"}, "names no muscles in its walker map"),
])
def test_a_residual_that_does_not_fit_is_refused_naming_it(kwargs, fragment):
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    with pytest.raises(ValueError) as e:
        AmputeeWalkTrunkEnv(**kwargs)
    assert fragment in str(e.value), str(e.value)


def test_the_default_gains_are_the_published_ones_per_maximum_force():
    """Spot checks against ControlParams.m (section 2): the gains per newton there are per
    F_max here; TA's length offset is 1 − w/2 with Geyer's width w = 0.56."""
    g = ReflexGains()
    assert (g.G_sol, g.G_sol_ta, g.G_gas, g.G_vas, g.G_ta) == (1.2, 0.4, 1.1, 1.5, 1.1)
    assert g.l_off_ta == pytest.approx(0.72)
    assert g.kp_trunk == pytest.approx(1.0 / np.deg2rad(30.0)) and g.lean_ref_rad == pytest.approx(np.deg2rad(6.0))
    assert (DELAYS_S["hip"], DELAYS_S["knee"], DELAYS_S["ankle"]) == (0.005, 0.010, 0.020)


def test_gains_between_speed_nodes_interpolate_each_gains_logarithm():
    slow = {"G_sol": 1.0, "k_lean": 2.0}
    fast = {"G_sol": 4.0, "k_lean": 0.5, "p_vas": 0.02}
    nodes = [(1.3, fast), (0.8, slow)]  # in any order
    mid = gains_between(nodes, 1.05)  # halfway: the geometric mean of the two
    assert mid["G_sol"] == pytest.approx(2.0, rel=1e-12) and mid["k_lean"] == pytest.approx(1.0, rel=1e-12)
    # a gain one node leaves out is the published one there
    assert mid["p_vas"] == pytest.approx(np.sqrt(ReflexGains().p_vas * 0.02), rel=1e-12)
    quarter = gains_between(nodes, 0.925)
    assert quarter["G_sol"] == pytest.approx(4.0 ** 0.25, rel=1e-12)
    assert gains_between(nodes, 0.8) == ReflexGains.from_mapping(slow).as_dict()  # a node: its own gains
    assert gains_between([(1.1, slow)], 1.1)["G_sol"] == 1.0
    for bad, fragment in (([(0.8, slow), (1.3, fast)], "outside the nodes' range"),
                          ([(0.8, slow), (0.8, fast)], "two nodes at one speed"),
                          ([(0.8, {"G_sol": -1.0}), (1.3, fast)], "not positive"),
                          ([(0.8, {"G_nope": 1.0}), (1.3, fast)], "unknown"),
                          ([], "at least one")):
        with pytest.raises(ValueError, match=fragment):
            gains_between(bad, 1.4 if "range" in fragment else 1.0)


def test_the_tuning_refuses_to_unpickle_a_state_others_can_write(tmp_path):
    """experiments/tune_reflex.py resumes by unpickling its cma.pkl: a file writable by
    others is refused before it is read."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    marker = tmp_path / "ran"
    (tmp_path / "cma.pkl").write_bytes(
        b"cos\nsystem\n(V" + f"touch {marker}".encode() + b"\ntR.")
    (tmp_path / "cma.pkl").chmod(0o666)
    r = subprocess.run([sys.executable, str(root / "experiments" / "tune_reflex.py"), str(tmp_path), "--minutes", "1"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "writable by others" in r.stderr, r.stderr
    assert not marker.exists()


def test_a_walking_start_carries_the_contacts_stick_slip_state():
    """experiments/tune_reflex.py starts the muscle walker from the scripted person's state on
    the trunk walker. The contacts' stick-slip state (mode and anchor) is part of a state's
    parameters, and it is carried over: the prosthetic ball's anchor is the trunk walker's,
    not the standing start's, and from seed 1001's state, where the ball sticks, the first
    steps solve (with the standing start's anchor, 3.4 m behind, Newton failed at once)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "experiments"))
    import tune_reflex as T

    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    env = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", gait_samples=False)
    start = T.walking_state(1.1, 1001)
    r = T.episode(env, start, {}, 0.2, 1001)
    assert r["time_s"] == pytest.approx(0.2) and not r["fell"], r
    env.reset(seed=1001)
    T.episode(env, start, {}, 0.0, 1001)
    trunk = T.trunk_cs()
    from amputee_gym.solver.carry import contact_state_params

    names = contact_state_params(env.cs)
    assert len(names) == 16 and "ball_prosthetic.anchor_x" in names  # four contacts' mode, direction, anchor
    for name in names:
        assert env.sim.state.p[env.cs.param(name)] == start.p[trunk.param(name)], name


@pytest.mark.slow
@pytest.mark.parametrize("name, speed", [("amputee_1.1", 1.1), ("amputee_1.1_robust", 1.1), ("amputee_1.3", 1.3)])
def test_the_tuned_amputee_walks_from_starts_it_was_not_tuned_on(name, speed):
    """Each committed gain set with its hydraulic setting (configs/reflex/NAME.json,
    experiments/tune_reflex.py --body amputee) walks 10 s from the first two held-out starts
    (seeds 1000 and 1001; docs/results.md §19 has all twenty), within 0.1 m/s of its node."""
    import json
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "experiments"))
    import tune_reflex as T

    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    entry = json.loads((root / "configs" / "reflex" / f"{name}.json").read_text())
    assert entry["speed_m_s"] == speed
    env = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", gait_samples=False)
    action = np.asarray(entry["damping_action"], dtype=np.float32)
    for seed in (1000, 1001):
        r = T.episode(env, T.walking_state(speed, seed), entry["gains"], 10.0, seed, action)
        assert not r["fell"] and abs(r["speed_m_s"] - speed) < 0.1, (seed, r)


def test_the_envs_walking_start_is_the_tunings_bit_for_bit():
    """``start="walking"`` starts each episode as experiments/tune_reflex.py's episodes start
    (the scripted person's state after 4 s at the commanded speed, seeded as the reset, carried
    onto the muscle walker): the same seed walks the same trajectory, and a saved state
    continues bit for bit."""
    import json
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "experiments"))
    import tune_reflex as T

    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    entry = json.loads((root / "configs" / "reflex" / "amputee_1.1.json").read_text())
    act = np.asarray(entry["damping_action"], dtype=np.float32)
    env = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", gait_samples=False,
                              start="walking", target_speed_m_s=1.1, reflex_gains=entry["gains"])
    env.reset(seed=1003)
    for _ in range(25):
        env.step(act)
    saved = env.get_state()
    for _ in range(25):
        env.step(act)
    z_env = env.sim.state.z.copy()
    ref = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", gait_samples=False)
    r = T.episode(ref, T.walking_state(1.1, 1003), entry["gains"], 1.0, 1003, act)
    assert not r["fell"] and np.array_equal(z_env, ref.sim.state.z)
    assert float(env.sim.aux()["q"][env.body.hip_xy[0]]) > 4.0  # it starts where the lead-in ended
    env.set_state(saved)
    for _ in range(25):
        env.step(act)
    assert np.array_equal(env.sim.state.z, z_env)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"start": "walking"}, "start='walking' is the reflex person's start"),
    ({"model": "amputee_walker_muscle", "action_mode": "excitations", "start": "walking"}, "start='walking'"),
    ({"model": "amputee_walker_muscle", "action_mode": "damping", "start": "running"}, "start="),
])
def test_a_walking_start_without_the_reflex_person_is_refused(kwargs, fragment):
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    with pytest.raises(ValueError, match=fragment):
        AmputeeWalkTrunkEnv(gait_samples=False, **kwargs)


def test_a_walking_start_onto_ground_that_is_not_level_there_is_refused():
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    env = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", gait_samples=False,
                              start="walking", terrain={"kind": "slopes", "angle_deg": [2.0, 3.0], "segment_m": [1, 3]})
    with pytest.raises(ValueError, match="start='walking'.*not level"):
        env.reset(seed=0)
    env.close()
    assert env._lead is None


@pytest.mark.slow
def test_the_envs_walking_start_replays_the_recorded_tuning_episodes():
    """The robustness stage's gains carry the episodes of the candidate that won
    (configs/reflex/amputee_1.1_robust.json, search.tuning_episodes: recorded by
    experiments/tune_reflex.py --battery reflex_damping in its workers). The battery's own
    condition envs, from their walking start, walk three of them again, on level ground, a
    slope and rough ground: the distance to 1e-6 m and the metabolic energy to 1e-9 of it."""
    import json
    from pathlib import Path

    from amputee_gym.battery import load_battery
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    entry = json.loads((Path(__file__).resolve().parents[1] / "configs" / "reflex" / "amputee_1.1_robust.json")
                       .read_text())
    battery = load_battery("reflex_damping")
    act = np.asarray(entry["damping_action"], dtype=np.float32)
    recorded = {(r["condition"], r["seed"]): r for r in entry["search"]["tuning_episodes"]}
    for cond, seed in (("level", 0), ("slopes", 1001), ("rough", 2000)):
        rec = recorded[(cond, seed)]
        env = AmputeeWalkTrunkEnv(**{**battery.condition_kwargs(cond, "damping"), "reflex_gains": entry["gains"],
                                     "gait_samples": False})
        env.reset(seed=seed)
        hip = env.body.hip_xy[0]
        x0, e0 = float(env.sim.aux()["q"][hip]), env.sim.state.energy.metabolic
        for _ in range(500):
            if env.step(act)[2]:
                break
        assert env.sim.state.t == pytest.approx(rec["time_s"], abs=1e-9), cond
        assert float(env.sim.aux()["q"][hip]) - x0 == pytest.approx(rec["distance_m"], abs=1e-6), cond
        assert env.sim.state.energy.metabolic - e0 == pytest.approx(rec["metabolic_J"], rel=1e-9), cond
        env.close()


def test_the_walking_start_hands_over_at_the_sound_legs_heel_strike():
    """The walking start is the scripted person's state at a heel strike of its sound leg:
    that foot has just landed ahead of the prosthetic one, which still carries load (double
    support's start), and the lead-in had it in the air for the gait lab's least swing before."""
    from amputee_gym.env.trunk_walk import WALKING_LEAD_IN_S, AmputeeWalkTrunkEnv, scripted_walking_state
    from amputee_gym.gait_lab.measures import MIN_SWING_S, TOE_OFF_FORCE_N

    lead = AmputeeWalkTrunkEnv(action_mode="damping", target_speed_m_s=1.1, gait_samples=False)
    for seed in (2, 16):
        s = scripted_walking_state(1.1, seed, lead)
        aux = lead.sim.aux(s)
        L, q = lead.cs.aux_layout, aux["q"]
        load = {leg: sum(float(aux["raw"][L.index(f"{c}.normal_force")]) for c in names)
                for leg, names in lead.body.contacts.items()}
        x = {leg: np.mean([q[lead.cs.index(lead.model.element(c).nodes[0], "x")] for c in names])
             for leg, names in lead.body.contacts.items()}
        assert load["sound"] > TOE_OFF_FORCE_N and load["prosthetic"] > TOE_OFF_FORCE_N, (seed, load)
        assert x["sound"] > x["prosthetic"] + 0.3, (seed, x)
        assert WALKING_LEAD_IN_S <= s.t < WALKING_LEAD_IN_S + 1.5, s.t
        # one control step earlier the foot was in the air, and had been for MIN_SWING_S
        lead.reset(seed=seed)
        a = np.asarray(lead.actions.nominal(), dtype=np.float32)
        loads = []
        while lead.sim.state.t < s.t - 1e-9:
            lead.step(a)
            loads.append(sum(float(lead.sim.aux()["raw"][L.index(f"{c}.normal_force")])
                             for c in lead.body.contacts["sound"]))
        k = int(round(MIN_SWING_S / lead.control_dt))
        assert max(loads[-1 - k:-1]) <= TOE_OFF_FORCE_N < loads[-1], (seed, loads[-1 - k:])
    lead.close()


@pytest.mark.slow
def test_the_walking_start_is_reached_at_every_speed_node():
    """The lead-in walks the hydraulic at its nominal setting, where the scripted person
    walks on past its hand-over at 0.8, 1.1 and 1.3 m/s (at the damping action's middle it
    fell in the lead-in at 0.8 m/s on seeds 0 and 1)."""
    from amputee_gym.env.trunk_walk import WALKING_LEAD_IN_S, AmputeeWalkTrunkEnv, scripted_walking_state

    for v in (0.8, 1.1, 1.3):
        lead = AmputeeWalkTrunkEnv(action_mode="damping", target_speed_m_s=v, gait_samples=False)
        for seed in (0, 1):
            assert scripted_walking_state(v, seed, lead).t >= WALKING_LEAD_IN_S
            a = np.asarray(lead.actions.nominal(), dtype=np.float32)
            for _ in range(50):  # and walks on for 1 s from it
                assert not lead.step(a)[2], (v, seed)
        lead.close()


def test_the_reflex_baseline_walks_the_tunings_episode(tmp_path):
    """``amputee-gym evaluate reflex`` walks the committed amputee gains (by default the
    robustness stage's) with their hydraulic setting from the walking start: its episode is experiments/tune_reflex.py's own on the
    same seed (that harness carries the start onto the muscle walker itself)."""
    import json
    import sys
    from pathlib import Path

    from amputee_gym.training.evaluate import main

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "experiments"))
    import tune_reflex as T

    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    out = tmp_path / "r.json"
    assert main(["reflex", "--episodes", "1", "--seconds", "2", "--json", str(out)]) == 0
    res = json.loads(out.read_text())["summary"]
    entry = json.loads((root / "configs" / "reflex" / "amputee_1.1_robust.json").read_text())
    env = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", gait_samples=False)
    r = T.episode(env, T.walking_state(1.1, 1000), entry["gains"], 2.0, 1000,
                  np.asarray(entry["damping_action"], dtype=np.float32))
    assert res["fall_rate"] == 0.0 and not r["fell"]
    assert res["distance_m_mean"] == pytest.approx(r["distance_m"], abs=1e-9) and r["distance_m"] > 1.8


@pytest.mark.parametrize("argv, fragment", [
    (["reflex", "--gains", "configs/reflex/able_1.1.json"], "not an amputee's gains file"),
    (["reflex", "--gains", "no/such.json"], "--gains no/such.json: not an amputee's gains file"),
    (["reflex", "--speed", "1.5"], "--speed 1.5: the reflex baseline starts"),
    (["reflex", "--config", "configs/train/trunk_damping.yaml"], "--config: the reflex baseline walks"),
    (["reflex", "--start-noise", "0.01"], "--start-noise: the reflex baseline starts"),
    (["scripted", "--gains", "configs/reflex/amputee_1.1.json"], "--gains: the reflex baseline's gains file"),
])
def test_a_reflex_baseline_that_cannot_run_is_refused_naming_why(argv, fragment):
    from pathlib import Path

    from amputee_gym.training.evaluate import main

    root = Path(__file__).resolve().parents[1]
    argv = [str(root / a) if a.startswith("configs/") else a for a in argv]
    with pytest.raises(SystemExit, match=fragment.replace("(", r"\(")):
        main(argv + ["--episodes", "1", "--seconds", "0.1"])
