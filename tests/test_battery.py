"""Batteries (amputee_gym/battery.py) and the terrain drawn per episode
(amputee_gym/env/terrain_draw.py): the Wilson interval against scipy's, each terrain
kind against its definition, and every mistake in a battery or a command named."""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from amputee_gym import battery as bat
from amputee_gym.env.terrain_draw import TerrainDraw
from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

ROOT = Path(__file__).resolve().parents[1]


# --------------------------------------------------------------------------- Wilson


@pytest.mark.parametrize("n", [7, 20, 50, 250])
def test_the_wilson_interval_has_its_closed_forms(n):
    """Wilson's interval (Wilson 1927) in closed form at its ends: 0 of n gives
    [0, z²/(n + z²)], n of n gives [n/(n + z²), 1]; and k of n mirrors n − k of n."""
    z2 = 1.959963984540054 ** 2  # the 97.5 % point of the standard normal, squared
    assert bat.wilson_interval(0, n) == pytest.approx((0.0, z2 / (n + z2)), abs=1e-12)
    assert bat.wilson_interval(n, n) == pytest.approx((n / (n + z2), 1.0), abs=1e-12)
    for k in (1, n // 3, n // 2):
        lo, hi = bat.wilson_interval(k, n)
        mlo, mhi = bat.wilson_interval(n - k, n)
        assert lo == pytest.approx(1 - mhi, abs=1e-12) and hi == pytest.approx(1 - mlo, abs=1e-12)
        p, d = k / n, 1 + z2 / n  # and inside: the score interval's centre and half-width
        assert (lo + hi) / 2 == pytest.approx((p + z2 / (2 * n)) / d, abs=1e-12)


def test_the_wilson_interval_refuses_impossible_counts():
    with pytest.raises(ValueError, match="0 <= falls <= n"):
        bat.wilson_interval(5, 4)


# --------------------------------------------------------------------------- terrain draws


def test_each_terrain_kind_is_what_it_says():
    rng = np.random.default_rng(0)
    # slopes: level to flat_until_m, then straight pieces of drawn grades within the range
    t = TerrainDraw.build({"kind": "slopes", "angle_deg": [-5, 5], "segment_m": [2, 3], "flat_until_m": 0.5}).draw(rng)
    x = np.linspace(-1.0, 0.35, 50)
    assert np.abs(t.height(x)).max() < 1e-12
    grades = np.degrees(np.arctan(t.slope_at(np.linspace(1.0, 30.0, 3000))))
    assert grades.min() >= -5.0 - 1e-6 and grades.max() <= 5.0 + 1e-6 and grades.std() > 1.0
    # step down: the drawn depth, at the drawn place
    d = TerrainDraw.build({"kind": "step_down", "depth_m": 0.07, "x_m": [4, 5]})
    t = d.draw(np.random.default_rng(1))
    assert t.height(3.9) == pytest.approx(0.0, abs=1e-12) and t.height(5.1) == pytest.approx(-0.07, abs=1e-12)
    x_step = float(np.interp(-0.035, -t.height(np.linspace(3.9, 5.1, 20001))[::-1] * -1, np.linspace(3.9, 5.1, 20001)))
    assert 4.0 <= x_step <= 5.0
    # rough: its RMS where it is rough, a new profile each episode, the same for the same generator
    r = TerrainDraw.build({"kind": "rough", "rms_m": 0.01, "correlation_m": 0.2})
    a, b = r.draw(np.random.default_rng(2)), r.draw(np.random.default_rng(3))
    xs = np.linspace(2.0, 39.0, 5000)
    assert float(np.std(a.height(xs))) == pytest.approx(0.01, rel=0.15)
    assert a != b and a == r.draw(np.random.default_rng(2))
    assert not r.fixed and TerrainDraw.build({"kind": "step_down", "depth_m": 0.07, "x_m": 4.0}).fixed


def test_a_terrain_mix_draws_each_part_with_its_probability():
    """``kind: mix``: over 400 draws each part comes up within 4 binomial SDs of its
    weight's share, a drawn part is that part's own draw (a step down at its place, a
    level walkway), and the same generator replays the same terrains."""
    mix = TerrainDraw.build({"kind": "mix", "weights": [1, 3], "of": [
        {"kind": "flat"}, {"kind": "step_down", "depth_m": 0.1, "x_m": [4, 5]}]})
    rng = np.random.default_rng(5)
    assert mix.probabilities == pytest.approx((0.25, 0.75), abs=1e-15)
    draws = [mix.draw(rng) for _ in range(400)]
    steps = [t for t in draws if len(t.y) > 1]
    n, p = len(draws), 0.75
    assert abs(len(steps) - n * p) < 4 * math.sqrt(n * p * (1 - p))
    assert all(t.height(5.2) == pytest.approx(-0.1, abs=1e-12) and t.height(3.9) == pytest.approx(0.0, abs=1e-12)
               for t in steps[:20])
    assert not mix.fixed and TerrainDraw.build({"kind": "mix", "of": [{"kind": "flat"}]}).fixed
    again = np.random.default_rng(5)
    assert [mix.draw(again) for _ in range(50)] == draws[:50]


@pytest.mark.parametrize("spec, words", [
    ({"kind": "mix", "of": []}, "list of 1 to 64"),
    ({"kind": "mix", "of": [{"kind": "flat"}], "weights": [1, 2]}, "'weights' must be 1 numbers"),
    ({"kind": "mix", "of": [{"kind": "flat"}, {"kind": "slope"}]}, "of[1]"),
    ({"kind": "mix", "of": [{"kind": "mix", "of": [{"kind": "flat"}]}]}, "or another mix"),
    ({"kind": "mix", "of": [{"kind": "flat"}, None]}, "of[1]=None"),
    ({"kind": "mix", "of": [{"kind": "flat"}, {"kind": "flat"}], "weights": [1e308, 1e308]}, None),
    ({"kind": "mix", "of": [{"kind": "flat"}], "p": [1]}, "unknown ['p']"),
])
def test_a_bad_terrain_mix_names_the_entry(spec, words):
    if words is None:  # huge weights are normalised without overflow
        assert TerrainDraw.build(spec).probabilities == (0.5, 0.5)
        return
    with pytest.raises(ValueError) as e:
        AmputeeWalkTrunkEnv(action_mode="damping", gait_samples=False, terrain=spec)
    assert words in str(e.value)


@pytest.mark.parametrize("spec, words", [
    ({"kind": "stairs"}, "'kind' one of"),
    ({"kind": "slope"}, "missing ['angle_deg']"),
    ({"kind": "slope", "angle_deg": 3, "grade": 1}, "unknown ['grade']"),
    ({"kind": "slope", "angle_deg": 30}, "within [-15, 15] deg"),
    ({"kind": "rough", "rms_m": [0.02, 0.01], "correlation_m": 0.2}, "(low, high) range"),
    ({"kind": "step_down", "depth_m": 0.05, "x_m": 0.55}, "past flat_until_m"),
    ({"kind": "slope", "angle_deg": 3, "flat_until_m": 0.1}, "flat_until_m"),
])
def test_a_bad_terrain_mapping_names_the_field(spec, words):
    with pytest.raises(ValueError) as e:
        AmputeeWalkTrunkEnv(action_mode="damping", gait_samples=False, terrain=spec)
    assert words in str(e.value)


def test_the_env_draws_a_terrain_per_episode_and_replays_it():
    env = AmputeeWalkTrunkEnv(action_mode="damping", gait_samples=False,
                              terrain={"kind": "step_down", "depth_m": [0.02, 0.1], "x_m": [2, 6]})
    env.reset(seed=1)
    t1 = env.terrain
    assert env.sim.terrain is t1 and t1.height(10.0) < -0.019
    env.reset(seed=2)
    assert env.terrain != t1
    env.reset(seed=1)
    assert env.terrain == t1
    a = env.nominal_action()
    for _ in range(10):
        env.step(a)
    st = env.get_state()
    first = [env.step(a)[0] for _ in range(10)]
    env.reset(seed=2)
    env.set_state(st)
    assert env.terrain == t1
    np.testing.assert_array_equal(np.array(first), np.array([env.step(a)[0] for _ in range(10)]))


# --------------------------------------------------------------------------- batteries


def _battery(tmp_path: Path, monkeypatch, data: dict, name: str = "tiny") -> str:
    monkeypatch.setattr(bat, "BATTERY_DIR", tmp_path)
    (tmp_path / f"{name}.yaml").write_text(yaml.safe_dump(data))
    return name


TINY = {"name": "tiny", "episodes": 2, "seconds": 2.5, "seed": 100, "env": {"target_speed_m_s": 1.1},
        "conditions": {"level": {}, "step": {"terrain": {"kind": "step_down", "depth_m": 0.05, "x_m": 2.0}}}}


def test_a_battery_runs_every_condition_on_its_own_seeds(tmp_path, monkeypatch):
    from amputee_gym.evaluation import fixed_damping_policy

    b = bat.load_battery(_battery(tmp_path, monkeypatch, TINY))
    assert b.seeds(0) == [100, 101] and b.seeds(1) == [1100, 1101]
    rows = bat.run_battery(b, fixed_damping_policy(50.0, 50.0), "damping")
    assert list(rows) == ["level", "step"]
    for r in rows.values():
        assert r["episodes"] == 2 and r["falls"] == 0 and r["fall_rate_wilson95"] == list(bat.wilson_interval(0, 2))
        assert r["distance_m"] > 0.2 and math.isfinite(r["positive_work_J_per_m"])
        per = r["episodes_by_seed"]
        assert [e["seed"] for e in per] == (b.seeds(0) if r is rows["level"] else b.seeds(1))
        assert sum(e["fell"] for e in per) == r["falls"]
        assert np.mean([e["distance_m"] for e in per]) == pytest.approx(r["distance_m"], rel=1e-12)
        assert np.mean([e["positive_work_J_per_m"] for e in per]) == pytest.approx(r["positive_work_J_per_m"], rel=1e-12)
    text = bat.format_battery("t", rows)
    assert "level" in text and "step" in text


def test_a_battery_on_other_seeds_keeps_its_conditions_under_its_own_name(tmp_path, monkeypatch):
    """``with_seed``: the same conditions, condition k's episodes from the new seed +
    1000 k, under a name of its own (so the cached rows of the battery's own seeds stay);
    the battery's own seed is the battery; a seed whose last condition would pass 2^31 is
    refused."""
    b = bat.load_battery(_battery(tmp_path, monkeypatch, TINY))
    other = b.with_seed(7000)
    assert other.seeds(0) == [7000, 7001] and other.seeds(1) == [8000, 8001]
    assert other.name == "tiny-seed7000" and other.conditions == b.conditions and other.env == b.env
    assert b.with_seed(100) is b and b.name == "tiny" and b.seeds(0) == [100, 101]
    for bad in (2 ** 31 - 2000, -1, 1.5, True, "7000"):
        with pytest.raises(ValueError, match="give a whole number in \\[0, 2147481648\\)"):
            b.with_seed(bad)
    b.with_seed(2 ** 31 - 2001)
    for repeats in (99, 101, 1099, 1100, 1101):  # shares a seed of the first or the second condition
        with pytest.raises(ValueError, match="would repeat some of the battery's own"):
            b.with_seed(repeats)
    for apart in (98, 102, 1098, 1102, 2100):  # its seeds miss 100, 101, 1100 and 1101
        other = b.with_seed(apart)
        assert not set(other.seeds(0) + other.seeds(1)) & set(b.seeds(0) + b.seeds(1))


def test_the_battery_pools_its_conditions_falls():
    """40 falls in 100 episodes: Wilson's interval by hand, (p + z²/2n ± z √(p(1-p)/n + z²/4n²)) / (1 + z²/n)."""
    p = bat.pooled({"a": {"episodes": 50, "falls": 10}, "b": {"episodes": 50, "falls": 30}})
    assert (p["episodes"], p["falls"], p["fall_rate"]) == (100, 40, 0.4)
    assert p["fall_rate_wilson95"] == pytest.approx([0.3094, 0.4980], abs=5e-4)


@pytest.mark.parametrize("change, words", [
    ({"episodes": 0}, "episodes must be"),
    ({"seconds": "long"}, "seconds must be"),
    ({"conditions": {}}, "conditions must be"),
    ({"conditions": {"x": {"slope_deg": 3}}}, "not for a battery"),
    ({"conditions": {"../x": {}}}, "letters, digits"),
    ({"colour": "red"}, "unknown fields ['colour']"),
    ({"name": "../other"}, "must be the file's own name"),
    ({"episodes": 1001}, "episodes must be"),
])
def test_a_bad_battery_names_the_field(tmp_path, monkeypatch, change, words):
    name = _battery(tmp_path, monkeypatch, {**TINY, **change})
    with pytest.raises(ValueError) as e:
        bat.load_battery(name)
    assert words in str(e.value)


@pytest.mark.parametrize("text, words", [("seconds: [1\n", "not valid YAML"),
                                         ("seed: " + "7" * 5000 + "\n", "holds a number YAML cannot read (Exceeds the limit")])
def test_a_battery_file_yaml_cannot_read_is_named(tmp_path, monkeypatch, text, words):
    monkeypatch.setattr(bat, "BATTERY_DIR", tmp_path / "configs" / "battery")
    (tmp_path / "configs" / "battery").mkdir(parents=True)
    (tmp_path / "configs" / "battery" / "tiny.yaml").write_text(text)
    with pytest.raises(ValueError) as e:
        bat.load_battery("tiny")
    assert str(e.value).startswith("configs/battery/tiny.yaml: " + words.split(" (")[0]) and words in str(e.value)


@pytest.mark.parametrize("name", ["../../etc/passwd", "a/b", "", "x" * 65, "no_such_battery"])
def test_a_battery_name_never_becomes_a_path(name):
    with pytest.raises(ValueError) as e:
        bat.load_battery(name)
    assert "letters, digits" in str(e.value) or "no such battery" in str(e.value)


def test_a_trained_controller_brings_what_it_senses_and_nothing_of_its_training_ground(tmp_path, monkeypatch):
    """A run's env arguments reach a condition only where they say what the controller
    observes and how its actions map to the device (these win over the battery's) and
    how it senses (the battery's sensing wins: a condition may test noise); the run's
    training terrain, pushes and randomisation stay out."""
    b = bat.load_battery(_battery(tmp_path, monkeypatch, {**TINY, "env": {
        "target_speed_m_s": 1.1, "sensing": {"noise_std": 0.0}, "damping_bounds": [0.0, 3000.0]}}))
    trained = {"id": "AmputeeWalkTrunk-v1", "observation": "full", "sensing": {"noise_std": 0.05},
               "damping_bounds": (0.0, 2000.0), "terrain": {"kind": "rough", "rms_m": 0.02},
               "push": {"impulse_Ns": 40}, "randomize": {"friction": [0.3, 0.8]}, "reward_weights": {"alive": 1}}
    level = b.condition_kwargs("level", "damping", trained)
    assert level == {"observation": "full", "damping_bounds": (0.0, 2000.0), "sensing": {"noise_std": 0.0},
                     "target_speed_m_s": 1.1, "action_mode": "damping"}
    assert b.condition_kwargs("step", "damping", trained)["terrain"] == TINY["conditions"]["step"]["terrain"]
    # a residual person's reach is how its actions map to the muscles: judged as trained
    person = {"id": "AmputeeWalkTrunk-v1", "action_mode": "body_residual", "residual_fraction": 0.1,
              "observation": "full"}
    kw = b.condition_kwargs("level", "body_residual", person)
    assert kw["residual_fraction"] == 0.1
    env = AmputeeWalkTrunkEnv(**kw, gait_samples=False)
    assert set(env.residual_fraction.values()) == {0.1}


def test_the_committed_batteries_load():
    names = bat.available()
    assert names
    for n in names:
        b = bat.load_battery(n)
        assert b.episodes >= 50
        for c in b.conditions:
            AmputeeWalkTrunkEnv(**b.condition_kwargs(c, "damping"), gait_samples=False).close()


@pytest.mark.parametrize("args, words", [
    (["passive", "--battery", "trunk_damping"], "must be a run folder of AmputeeWalkTrunk-v1 or one of"),
    (["no/such/run", "--battery", "trunk_damping"], "must be a run folder"),
    (["hip_level", "--battery", "trunk_damping"], "trained on AmputeeWalk-v1"),
    (["hip_level", "--battery", "trunk_damping", "--model", "selected"],
     "no selected model"),
    (["fixed_damping", "--battery", "trunk_damping", "--damping", "x"], "give c_flex,c_ext"),
    (["fixed_damping", "--battery", "trunk_damping", "--damping", "50,5000"], "device's range"),
    (["scripted", "--battery", "trunk_damping", "--condition", "moon"], "not in battery"),
    (["scripted", "--battery", "../x"], "letters, digits"),
    (["scripted", "--damping", "50,50"], "give --battery NAME"),
    (["scripted", "--battery", "trunk_damping", "--episodes", "51"], "give 1 to 50"),
    (["scripted", "--battery", "trunk_damping", "--seconds", "5"], "--seconds: not with --battery"),
    (["scripted", "--battery", "trunk_damping", "--action-noise", "0.1"], "--action-noise: not with --battery"),
    (["scripted", "--battery", "trunk_damping", "--battery-seed", "-1"], "--battery-seed: battery seed -1: give"),
    (["scripted", "--battery-seed", "70000"], "give --battery NAME"),
    (["scripted", "--battery", "trunk_damping", "--battery-seed", "50001"], "would repeat some of the battery's own"),
    (["scripted", "--battery", "trunk_damping", "--json", "/no/such/folder/x.json"], "does not exist; create it first"),
])
def test_the_battery_command_refuses_mistakes_in_one_line(args, words):
    from amputee_gym.training import evaluate

    with pytest.raises(SystemExit) as e:
        evaluate.main(args)
    assert words in str(e.value.code) and "\n" not in str(e.value.code)


@pytest.mark.parametrize("text, fragment", [
    ("name: tiny\nconditions:\n  level: {}\n  level: {push: 20}\n", "level"),                      # a repeated name
    ("name: tiny\nenv: []\nconditions:\n  level: {}\n", "env must be a mapping"),
    ("name: tiny\nseconds: 0.001\nconditions:\n  level: {}\n", "seconds must be a number in [0.02, 600]"),
    ("name: tiny\nconditions:\n  shove: {push: -5}\n", "tiny.yaml: shove.push"),                  # the env's own check
    ("name: tiny\nconditions:\n  hills: {terrain: {kind: slopes, angle_deg: [-40, 40]}}\n", "hills.terrain"),
    ("name: tiny\nconditions:\n  noisy: {sensing: {noise_std: 1.0e308}}\n", "noisy.sensing"),
])
def test_a_batterys_bad_condition_is_refused_when_it_is_read(tmp_path, monkeypatch, text, fragment):
    """Every condition goes through the env's argument checks as the battery is read,
    before any episode; a repeated key and a list for a mapping are refused too."""
    monkeypatch.setattr(bat, "BATTERY_DIR", tmp_path)
    (tmp_path / "tiny.yaml").write_text(text)
    with pytest.raises(ValueError, match=re.escape(fragment)):
        bat.load_battery("tiny")


def test_the_reflex_persons_battery_walks_the_committed_gains():
    import json

    b = bat.load_battery("reflex_damping")
    committed = json.loads((Path(__file__).resolve().parents[1] / "configs" / "reflex" / "amputee_1.1_robust.json")
                           .read_text())["gains"]
    assert b.env["reflex_gains"] == committed
    kw = b.condition_kwargs("slopes", "damping")
    assert (kw["model"], kw["person"], kw["start"]) == ("amputee_walker_muscle", "reflex", "walking")
    # the walking start leaves every contact at x = 4.9-5.0 m: every condition's ground is level there
    for name in b.conditions:
        terrain = b.condition_kwargs(name, "damping").get("terrain")
        assert terrain is None or terrain["flat_until_m"] >= 6.0


def test_who_walks_is_the_battery_envs_alone_and_a_controller_of_another_walker_is_refused(tmp_path, monkeypatch):
    b = bat.load_battery("reflex_damping")
    trunk = bat.load_battery("trunk_damping")
    data = {**TINY, "conditions": {"level": {}, "other": {"model": "amputee_walker_muscle"}}}
    with pytest.raises(ValueError, match="who walks is the battery env"):
        bat.load_battery(_battery(tmp_path, monkeypatch, data, name="bodies"))
    for ctl in ({"model": "amputee_walker_trunk"}, {"observation": "default"}):  # named, or the default walker
        with pytest.raises(ValueError, match="its walker is model 'amputee_walker_muscle'.*'amputee_walker_trunk'"):
            b.condition_kwargs("level", "damping", controller=ctl)
    with pytest.raises(ValueError, match="its walker is model 'amputee_walker_trunk'"):
        trunk.condition_kwargs("push", "damping", controller={"model": "amputee_walker_muscle"})
    assert trunk.condition_kwargs("push", "damping", controller={})["push"] == {"impulse_Ns": 50}
