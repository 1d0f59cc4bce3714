"""Hypothesis fuzzing of the three doors user input comes in by: model files, the env's
constructor, and the CLI's arguments.

Documented outcomes: a model file either loads or raises :class:`ModelError` with one
line naming the file; an env's constructor either raises ValueError/TypeError naming
one of the arguments it was given, or builds an env whose reset and first steps are
finite; the CLI exits with 0, 1 or 2 and never prints a traceback.
"""

from __future__ import annotations

import copy
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from amputee_gym.cli import build_parser, main
from amputee_gym.env import AmputeeWalkEnv
from amputee_gym.model import load_model
from amputee_gym.model.loader import model_from_dict
from amputee_gym.model.model import ModelError

ROOT = Path(__file__).resolve().parents[1]
CG = yaml.safe_load((ROOT / "amputee_gym" / "models" / "compass_gait.yaml").read_text())
TRACEBACK = "Traceback (most recent call last)"

# ======================================================================================
# (a) model files: a shipped model's tree, mutated
# ======================================================================================
_strings = st.one_of(
    st.sampled_from(["", "/", "..", "../..", "/etc/passwd", "a/b", "\x00", "a\x00b", ".hidden", "x" * 5000,
                     "H", "h1", "f1", "leg_right", "right", "theta", "x", "y", "R", "H", "F", "O", "torque",
                     "penalty", "multiplier", "negative", "1e400", "nan", "-0"]),
    st.text(max_size=12),
)
_floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, -0.0, 1e-300, -1.0, 1e300, -1e300, 1e9, 1e12, 360.0, 361.0]))
_scalars = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 12, 10 ** 12), _floats, _strings)
_values = st.recursive(_scalars, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                         st.dictionaries(_strings, inner, max_size=3)),
                       max_leaves=8)


def _paths(tree: Any, prefix: tuple = ()) -> list[tuple]:
    """Every place in a parsed YAML tree: a tuple of keys and indices from the root."""
    out = [prefix] if prefix else []
    if isinstance(tree, dict):
        for k, v in tree.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            out += _paths(v, prefix + (i,))
    return out


def _parent(tree: Any, path: tuple) -> Any:
    for k in path[:-1]:
        tree = tree[k]
    return tree


_ops = st.lists(st.tuples(st.sampled_from(["replace", "delete", "duplicate", "rename"]), st.integers(0, 10 ** 6),
                          _values), min_size=1, max_size=3)


def _mutate(d: dict, ops: list) -> dict:
    for op, pick, value in ops:
        places = _paths(d)
        if not places:
            break
        path = places[pick % len(places)]
        parent, key = _parent(d, path), path[-1]
        if op == "replace":
            parent[key] = value
        elif op == "delete":
            del parent[key]
        elif op == "duplicate" and isinstance(parent, list):
            parent.insert(key, copy.deepcopy(parent[key]))
        elif op == "rename" and isinstance(parent, dict) and isinstance(value, (str, int, float, bool, type(None))):
            parent[value] = parent.pop(key)
    return d


def _check_model_error(exc: ModelError, source: str) -> None:
    msg = str(exc)
    assert msg.startswith(source), msg[:300]
    assert "\n" not in msg and len(msg) < 2000, msg[:300]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ops=_ops)
def test_mutated_models_load_or_raise_one_model_error(ops):
    d = _mutate(copy.deepcopy(CG), ops)
    try:
        model_from_dict(d, source="fuzz.yaml")
    except ModelError as exc:
        _check_model_error(exc, "fuzz.yaml")


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ops=_ops, cut=st.integers(0, 10 ** 6), junk=st.binary(max_size=8))
def test_mutated_model_files_load_or_raise_one_model_error(ops, cut, junk):
    # through the file: the tree dumped as YAML, with a few bytes spliced in somewhere
    d = _mutate(copy.deepcopy(CG), ops)
    try:
        text = yaml.safe_dump(d, allow_unicode=True).encode()
    except (yaml.YAMLError, UnicodeEncodeError):
        assume(False)
    k = cut % (len(text) + 1)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.yaml"
        path.write_bytes(text[:k] + junk + text[k:])
        try:
            load_model(path)
        except ModelError as exc:
            _check_model_error(exc, str(path))


# ======================================================================================
# (b) the env's constructor
# ======================================================================================
_bad = st.one_of(st.none(), st.booleans(), _floats, st.integers(-10 ** 9, 10 ** 9), _strings,
                 st.lists(_floats, max_size=3), st.dictionaries(_strings, _floats, max_size=2))
_weights = st.dictionaries(st.sampled_from(["forward", "energy", "alive", "step_length", "impact", "lead", "speed"]),
                           _floats, max_size=3)
ENV_ARGS = {
    "model": st.one_of(st.sampled_from(["amputee_walker", "compass_gait", "pendulum", "nope", "../x.yaml"]), _bad),
    "action_mode": st.one_of(st.sampled_from(["hip", "damping", "hip+damping", "legs"]), _bad),
    "slope_deg": st.one_of(st.floats(-12, 12), st.tuples(st.floats(-12, 12), st.floats(-12, 12)), _bad),
    "control_dt": st.one_of(st.sampled_from([0.002, 0.004, 0.02, 0.021, 1e6]), _bad),
    "sim_dt": st.one_of(st.sampled_from([1e-3, 2e-3, 0.1, 1e-9]), _bad),
    "reward_weights": st.one_of(_weights, _bad),
    "max_hip_torque": st.one_of(st.floats(-100, 2000), _bad),
    "damping_bounds": st.one_of(st.tuples(st.floats(-10, 2e5), st.floats(-10, 2e5)), _bad),
    "reset_noise_scale": st.one_of(st.floats(-0.1, 0.6), _bad),
    "randomize": st.one_of(st.dictionaries(st.sampled_from(["hat_mass", "foot_mass", "damping", "arm"]),
                                           st.floats(-0.5, 1.5), max_size=2), _bad),
    "fall_height": st.one_of(st.floats(-0.5, 2.5), _bad),
    "max_knee_flexion": st.one_of(st.floats(-1, 4), _bad),
    "render_mode": st.one_of(st.sampled_from([None, "rgb_array", "human", "x"]), _bad),
    "solver": st.one_of(st.dictionaries(st.sampled_from(["alpha", "tol_q", "max_iter", "max_cuts", "newton", "beta"]),
                                        st.one_of(_floats, st.integers(-5, 10 ** 7), _strings), max_size=2), _bad),
    "blas_threads": st.one_of(st.sampled_from([None, 1, 2]), _bad),
}


# one to three arguments an example, so that a good share of the examples builds an env
_env_kwargs = st.lists(st.sampled_from(sorted(ENV_ARGS)), min_size=1, max_size=3, unique=True).flatmap(
    lambda keys: st.fixed_dictionaries({k: ENV_ARGS[k] for k in keys}))


@settings(max_examples=int(os.environ.get("FUZZ_ENV_EXAMPLES", 100)), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(kwargs=_env_kwargs)
def test_env_constructor_refuses_by_name_or_builds_a_finite_env(kwargs):
    try:
        env = AmputeeWalkEnv(**kwargs)
    except (ValueError, TypeError) as exc:  # ModelError is a ValueError
        msg = str(exc)
        assert "\n" not in msg and len(msg) < 2000, msg[:300]
        assert any(name in msg for name in kwargs), (kwargs, msg)
        return
    obs, _ = env.reset(seed=0)
    assert np.all(np.isfinite(obs))
    for _ in range(3):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and math.isfinite(r), info
        if term:
            assert info.get("termination") or info.get("sim_failure")
            break


# ======================================================================================
# (c) the CLI's arguments
# ======================================================================================
_numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.integers(-10 ** 6, 10 ** 6).map(str),
                     st.sampled_from(["", "abc", "1e3", "0x10", "--", "-", "1:2:3", "inf", "-inf", "nan", "1e-400"]),
                     st.text(max_size=6))
_outputs = st.sampled_from(["{tmp}/out.json", "{tmp}/missing/x.json", "{tmp}", "", "-", "/proc/x.json",
                            "{tmp}/a.rrd", "/dev/null", "{ro}/x.json"])
_option = st.one_of(
    st.tuples(st.sampled_from(["--slope", "--dt", "--steps", "--duration", "--sweep", "--seconds"]), _numbers),
    st.tuples(st.sampled_from(["--json", "--rerun", "--png", "--plots"]), _outputs),
    st.tuples(st.sampled_from(["--quick", "--debug", "-h", "--bogus"]), st.just(None)),
)


def _argv(command: str, model: str, options: list, tmp: str) -> list[str]:
    argv = [command] + ([model] if model else [])
    for opt, val in options:
        argv.append(opt)
        if val is not None:
            argv.append(val.replace("{tmp}", tmp).replace("{ro}", "/proc/sys"))
    return argv


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(command=st.sampled_from(["passive", "limit-cycle", "bench", "models", "walk"]),
       model=st.sampled_from(["compass_gait", "pendulum", "", "nope", "/dev/zero", "../x.yaml"]),
       options=st.lists(_option, max_size=4))
def test_cli_arguments_parse_or_exit_2(command, model, options):
    argv = _argv(command, model, options, "/nonexistent/amputee_fuzz")
    try:
        build_parser().parse_args(argv)
    except SystemExit as exc:
        assert exc.code in (0, 2)


@pytest.fixture(scope="module")
def fuzz_dir():
    """A scratch folder, also the working directory: what the CLI writes by default lands there."""
    here = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            yield tmp
        finally:
            os.chdir(here)


_run_option = st.one_of(
    st.tuples(st.sampled_from(["--slope"]), st.one_of(st.floats(-60, 60).map(repr), _numbers)),
    st.tuples(st.sampled_from(["--dt"]), st.sampled_from(["0.001", "0.002", "0.005", "0.01", "0.1", "0", "-1", "x"])),
    st.tuples(st.sampled_from(["--duration"]), st.sampled_from(["0.001", "0.05", "0.5", "0", "-1", "inf", "1e9"])),
    st.tuples(st.sampled_from(["--json", "--rerun"]), _outputs),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.function_scoped_fixture])
@pytest.mark.slow
@given(command=st.sampled_from(["passive", "limit-cycle"]), options=st.lists(_run_option, max_size=3))
def test_cli_runs_exit_0_1_or_2_without_a_traceback(command, options, fuzz_dir, capsys):
    if command == "limit-cycle":
        options = [(o, v) for o, v in options if o not in ("--duration", "--rerun")]
    argv = _argv(command, "compass_gait", options, fuzz_dir) + (["--steps", "1"] if command == "passive" else [])
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert code in (0, 1, 2), (argv, err[-2000:])
    assert TRACEBACK not in err, (argv, err[-2000:])
    if code:
        assert "error:" in err, (argv, err[-2000:])
    for leftover in Path(fuzz_dir).glob("*"):
        if leftover.is_file():
            leftover.unlink()



# ======================================================================================
# (d) battery files and --set values: mutated, then read as the commands read them
# ======================================================================================
_BATTERY = yaml.safe_load((ROOT / "configs" / "battery" / "trunk_damping.yaml").read_text())
_odd = st.one_of(st.none(), st.booleans(), st.integers(-10 ** 12, 10 ** 12), st.floats(allow_nan=True),
                 st.text(max_size=12), st.lists(st.floats(allow_nan=True), max_size=3),
                 st.dictionaries(st.text(max_size=6), st.integers(), max_size=2),
                 st.sampled_from(["../x", "/dev/zero", "1e308", "inf", "nan", [], {}, [[[]]], {"a": {"b": {}}}]))


_BATTERY_PATHS = _paths(_BATTERY)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                   HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.sampled_from(_BATTERY_PATHS), _odd), min_size=1, max_size=3))
def test_a_mutated_battery_loads_or_is_refused_in_one_line(edits, monkeypatch, tmp_path_factory):
    """Documented outcome: load_battery returns a Battery or raises ValueError with one line
    naming the battery's file; nothing else escapes, before any episode."""
    from amputee_gym import battery

    tree = copy.deepcopy(_BATTERY)
    for path, value in edits:
        node = tree
        try:
            for k in path[:-1]:
                node = node[k]
            node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue
    folder = tmp_path_factory.mktemp("batteries")
    (folder / "fuzzed.yaml").write_text(yaml.safe_dump({**tree, "name": "fuzzed"} if isinstance(tree, dict) else tree))
    monkeypatch.setattr(battery, "BATTERY_DIR", folder)
    try:
        b = battery.load_battery("fuzzed")
    except ValueError as e:
        msg = str(e)
        assert "fuzzed.yaml" in msg and "\n" not in msg.strip(), msg
        return
    assert b.conditions and 1 <= b.episodes <= 1000


_set_text = st.one_of(
    st.text(alphabet=st.characters(codec="utf-8"), max_size=40),
    st.builds(lambda k, v: f"{k}={v}", st.sampled_from(["ppo.learning_rate", "env.slope_deg", "env.reward_weights.forward",
                                                       "ppo.policy_kwargs.net_arch", "n_envs", "env.terrain", "x",
                                                       "env.target_speed_m_s", "eval.episodes", ""]),
              st.text(alphabet="[]{},:.-+e0123456789 'ab&*!|>\n", max_size=40)),
)


@settings(max_examples=300, deadline=None)
@given(item=_set_text)
def test_a_set_value_parses_or_is_refused_in_one_line(item):
    """Documented outcome: sweep.parse_set returns (key, values or range) or ends with one
    line (SystemExit) naming the --set item; nothing else escapes (no RecursionError,
    MemoryError or hang: the model loader's YAML limits hold)."""
    from amputee_gym.training.sweep import parse_set

    try:
        key, spec = parse_set(item)
    except SystemExit as e:
        msg = str(e)
        assert msg.startswith("--set ") and "\n" not in msg.strip(), msg
        return
    assert key and ("values" in spec and spec["values"] or "range" in spec)
