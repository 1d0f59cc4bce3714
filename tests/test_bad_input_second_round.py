"""Hostile and careless input, second round: policy and run folders, batteries, terrains and
vector envs. Each row is one input and its documented outcome: the exception class (or
SystemExit) and fragments of its one-line message, which name the thing at fault and what
would be valid. The planted-code test and the converter's refusal are in
tests/test_train_reliability.py; the fuzzing of batteries and ``--set`` in tests/test_fuzz.py.
"""

from __future__ import annotations

import json
import shutil
import zipfile
from pathlib import Path

import pytest
import yaml

from amputee_gym.policies import shipped_path

ROOT = Path(__file__).resolve().parents[1]
GOOD_STATS = json.loads((shipped_path("hip_level") / "vecnormalize.json").read_text())


def _policy_folder(tmp_path: Path, name: str = "hip_level") -> Path:
    folder = tmp_path / "policy"
    shutil.copytree(shipped_path(name), folder)
    return folder


def _stats(**change) -> str:
    d = json.loads(json.dumps(GOOD_STATS))
    for k, v in change.items():
        if k.startswith("obs_"):
            d["obs_rms"][k[4:]] = v
        else:
            d[k] = v
    return json.dumps(d)


# ---- (1) the statistics file of a policy folder --------------------------------------------
STATS_ROWS = {
    "not JSON": (b"\x80\x04\x95 a pickle", "not JSON"),
    "cut short": (_stats()[:200].encode(), "not JSON"),
    "another format": (_stats(format="VecNormalize 9").encode(), "its format is not"),
    "a list": (b"[1, 2, 3]", "its format is not"),
    "NaN mean": (_stats(obs_mean=[float("nan")] * 18).replace("NaN", "NaN").encode(), "not finite"),
    "negative variance": (_stats(obs_var=[-1.0] * 18).encode(), "negative variance"),
    "shapes differ": (_stats(obs_var=[1.0] * 17).encode(), "shapes (18,) and (17,)"),
    "empty mean": (_stats(obs_mean=[], obs_var=[]).encode(), "shapes (0,) and (0,)"),
    "nested mean": (_stats(obs_mean=[[0.0] * 18], obs_var=[[1.0] * 18]).encode(), "shapes (1, 18)"),
    "string in mean": (_stats(obs_mean=["a"] * 18).encode(), "ValueError"),
    "flag as text": (_stats(norm_obs="yes").encode(), "flag that is not true or false"),
    "infinite clip": (_stats(clip_obs=1e400).replace("Infinity", "Infinity").encode(), "not finite"),
    "missing count": (_stats(obs_count=None).replace('"count": null', '"cnt": 1').encode(), "KeyError"),
}


@pytest.mark.parametrize("row", sorted(STATS_ROWS))
def test_a_hostile_statistics_file_is_refused_in_one_line(row, tmp_path):
    from amputee_gym.training.policy_files import read_statistics

    content, fragment = STATS_ROWS[row]
    path = tmp_path / "vecnormalize.json"
    path.write_bytes(content)
    with pytest.raises(SystemExit, match="not VecNormalize statistics") as e:
        read_statistics(path)
    assert fragment in str(e.value) and str(path) in str(e.value) and "\n" not in str(e.value)


def test_a_huge_statistics_file_is_refused_unread(tmp_path):
    from amputee_gym.training.policy_files import MAX_STATISTICS_BYTES, read_statistics

    path = tmp_path / "vecnormalize.json"
    with open(path, "wb") as f:
        f.truncate(MAX_STATISTICS_BYTES + 1)
    with pytest.raises(SystemExit, match="larger than 16 MiB"):
        read_statistics(path)


# ---- (2) the model of a policy folder ------------------------------------------------------
def _write_zip(path: Path, members: dict[str, bytes]) -> None:
    with zipfile.ZipFile(path, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)


MODEL_ROWS = {
    "not a zip": (lambda f: (f / "model.zip").write_bytes(b"not a zip"), SystemExit, "incomplete model file"),
    "no weights": (lambda f: _write_zip(f / "model.zip", {"data": b"{}"}), SystemExit, "no policy weights"),
    "weights not tensors": (lambda f: _write_zip(f / "model.zip", {"data": b"{}", "policy.pth": b"junk"}),
                            SystemExit, "no policy weights"),
    "another env's weights": (lambda f: shutil.copy(shipped_path("trunk_damping") / "model.zip", f / "model.zip"),
                              SystemExit, "do not fit the policy its config describes"),
    "another net in the config": (lambda f: _edit_config(f, ppo={"policy_kwargs": {"net_arch": [8]}}), SystemExit,
                                  "do not fit the policy its config describes"),
    "a bad env argument": (lambda f: _edit_config(f, env={"max_hip_torque": "big"}), SystemExit,
                           "config.yaml: env.max_hip_torque"),
    "an unknown env argument": (lambda f: _edit_config(f, env={"bogus": 1}), SystemExit,
                                "env: unknown argument(s) ['bogus'] of AmputeeWalk-v1; valid:"),
    "another env id": (lambda f: _edit_config(f, env={"id": "Walker2d-v5"}), SystemExit, "env.id"),
    "statistics of another env": (lambda f: shutil.copy(shipped_path("trunk_damping") / "vecnormalize.json",
                                                        f / "vecnormalize.json"), SystemExit,
                                  "do not fit the policy its config describes"),
    "only the pickle": (lambda f: ((f / "vecnormalize.json").rename(f / "vecnormalize.pkl")), SystemExit,
                        "vecnormalize.pkl beside it is a pickle, which runs code when loaded, and is not read"),
}


def _edit_config(folder: Path, **sections) -> None:
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    for k, v in sections.items():
        for kk, vv in v.items():
            if isinstance(vv, dict) and isinstance(cfg[k].get(kk), dict):
                cfg[k][kk] = {**cfg[k][kk], **vv}
            else:
                cfg[k][kk] = vv
    (folder / "config.yaml").write_text(yaml.safe_dump(cfg))


@pytest.mark.parametrize("row", sorted(MODEL_ROWS))
def test_a_broken_policy_folder_is_refused_in_one_line(row, tmp_path):
    from amputee_gym.training.runs import run_policy

    folder = _policy_folder(tmp_path)
    plant, kind, fragment = MODEL_ROWS[row]
    plant(folder)
    with pytest.raises(kind) as e:
        run_policy(folder)
    assert fragment in str(e.value) and "\n" not in str(e.value).strip(), str(e.value)


def test_a_policy_of_another_envs_observation_is_refused_at_its_first_action(tmp_path):
    from amputee_gym.training.runs import run_policy

    folder = _policy_folder(tmp_path)
    for f in ("model.zip", "vecnormalize.json"):
        shutil.copy(shipped_path("trunk_damping") / f, folder / f)
    (folder / "config.yaml").write_text((shipped_path("trunk_damping") / "config.yaml").read_text())
    kwargs, policy = run_policy(folder)
    from amputee_gym.env import env_from_kwargs

    hip_env = env_from_kwargs(yaml.safe_load((shipped_path("hip_level") / "config.yaml").read_text())["env"])
    obs, _ = hip_env.reset(seed=0)
    with pytest.raises(SystemExit, match="the policy observes 7 values, this env gives 18"):
        policy(obs, hip_env)


# ---- (3) batteries, terrains, vector envs ---------------------------------------------------
def _battery(tmp_path, monkeypatch, **condition) -> None:
    from amputee_gym import battery

    tree = {"name": "b", "about": "", "episodes": 2, "seconds": 5.0, "conditions": {"c": condition}}
    (tmp_path / "b.yaml").write_text(yaml.safe_dump(tree))
    monkeypatch.setattr(battery, "BATTERY_DIR", tmp_path)
    battery.load_battery("b")


@pytest.mark.parametrize("condition, fragment", [
    ({"push": {"impulse_Ns": 20, "start_range_s": [6.0, 8.0]}}, "c.push: start_range_s begins at 6 s, at or after the "
                                                                "episode's end (5 s)"),
    ({"push": {"impulse_Ns": 20, "start_range_s": [5.0, 5.0]}}, "begins at 5 s, at or after the episode's end"),
    ({"terrain": {"kind": "step_down", "depth_m": 0.05, "x_m": 3.0, "length_m": 300.0}},
     "at the largest of its ranges the walkway cannot be built"),
    ({"terrain": {"kind": "step_down", "depth_m": 0.05, "x_m": 3.0, "length_m": [10.0, 260.0]}},
     "at most 200000"),
])
def test_a_battery_condition_that_could_not_run_is_refused_when_read(condition, fragment, tmp_path, monkeypatch):
    with pytest.raises(ValueError) as e:
        _battery(tmp_path, monkeypatch, **condition)
    assert fragment in str(e.value) and "b.yaml" in str(e.value), str(e.value)


def test_a_push_inside_the_episode_and_a_walkway_that_fits_are_accepted(tmp_path, monkeypatch):
    _battery(tmp_path, monkeypatch, push={"impulse_Ns": 20, "start_range_s": [1.0, 4.9]},
             terrain={"kind": "step_down", "depth_m": 0.05, "x_m": 3.0, "length_m": 240.0})


def test_a_walkway_too_long_for_the_terrain_is_refused_when_the_env_is_built():
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    with pytest.raises(ValueError, match=r"terrain=.*at the largest of its ranges the walkway cannot be built"):
        AmputeeWalkTrunkEnv(action_mode="damping", terrain={"kind": "step_down", "depth_m": 0.05, "x_m": 3.0,
                                                            "length_m": 300.0})


@pytest.mark.parametrize("which, kind, fragment", [
    ("BatchedVecEnv", ValueError, "env 1 \\(AmputeeWalkTrunkEnv\\) has observation space .* the envs of one vector "
                                  "env must share their spaces"),
    # Gymnasium's SyncVectorEnv, under BatchedVectorEnv, refuses them itself
    ("BatchedVectorEnv", RuntimeError, "sub-environments observation spaces are not equivalent"),
])
def test_envs_of_different_spaces_in_one_batched_vector_env_are_refused(which, kind, fragment):
    from amputee_gym.env import AmputeeWalkEnv
    from amputee_gym.env import batched_vec_env
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    cls = getattr(batched_vec_env, which)
    with pytest.raises(kind, match=fragment):
        cls([lambda: AmputeeWalkEnv(), lambda: AmputeeWalkTrunkEnv()])
    ok = cls([lambda: AmputeeWalkEnv(), lambda: AmputeeWalkEnv()])  # two of one kind: built
    ok.close()


# ---- (4) the converter of older run folders -------------------------------------------------
@pytest.mark.parametrize("setup, fragment", [
    (lambda p: p, "not a folder"),
    (lambda p: p.mkdir() or p, "no vecnormalize.pkl to convert"),
])
def test_the_converter_names_a_folder_it_cannot_convert(setup, fragment, tmp_path):
    from amputee_gym.training.policy_files import convert_run

    with pytest.raises(SystemExit, match=fragment):
        convert_run(setup(tmp_path / "run"))


# ---- (5) a run's evaluation history ---------------------------------------------------------
@pytest.mark.parametrize("content, fragment", [
    (b"PK\x03\x04 cut short", "not an evaluation history of train/ppo.py (BadZipFile"),
    (b"not a zip at all", "not an evaluation history of train/ppo.py"),
])
def test_a_corrupt_evaluation_history_is_named_before_a_resume_uses_it(content, fragment, tmp_path):
    from amputee_gym.training.run_folder import load_history

    path = tmp_path / "evaluations.npz"
    path.write_bytes(content)
    with pytest.raises(SystemExit, match="move it aside") as e:
        load_history(path)
    assert fragment in str(e.value)


def test_an_evaluation_history_of_mismatched_lengths_or_pickles_is_refused(tmp_path):
    import numpy as np

    from amputee_gym.training.run_folder import load_history

    path = tmp_path / "evaluations.npz"
    np.savez(path, timesteps=np.array([1, 2]), results=np.zeros((1, 3)), ep_lengths=np.zeros((2, 3), dtype=int))
    with pytest.raises(SystemExit, match="differ in number"):
        load_history(path)
    np.savez(path, timesteps=np.array([1]), results=np.array([[object()]], dtype=object), ep_lengths=np.ones((1, 1)))
    with pytest.raises(SystemExit, match="ValueError: Object arrays cannot be loaded when allow_pickle=False"):
        load_history(path)


@pytest.mark.parametrize("sensing, fragment", [
    ({"noise_std": 1e308}, "noise_std must be a number in [0, 1000]"),
    ({"noise_std": {"hip_height": 1e5}}, "noise_std['hip_height'] must be a number in [0, 1000]"),
])
def test_a_sensing_noise_past_any_entrys_range_is_refused(sensing, fragment):
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    with pytest.raises(ValueError) as e:
        AmputeeWalkTrunkEnv(action_mode="damping", sensing=sensing)
    assert fragment in str(e.value)


# ---- (6) the evaluation command's arguments: refused before any episode ---------------------
EVALUATE_ROWS = [
    (["hip_level", "--episodes", "0"], "--episodes 0: give a number of episodes in [1, 10000]"),
    (["hip_level", "--episodes", "-3"], "--episodes -3: give a number of episodes in [1, 10000]"),
    (["hip_level", "--episodes", "x"], "argument --episodes: invalid int value: 'x'"),
    (["hip_level", "--seconds", "0"], "--seconds 0: give a horizon in [0.02, 3600] s"),
    (["hip_level", "--seconds", "nan"], "--seconds nan: give a horizon in [0.02, 3600] s"),
    (["hip_level", "--seconds", "inf"], "--seconds inf: give a horizon in [0.02, 3600] s"),
    (["hip_level", "--action-noise", "-1"], "--action-noise -1.0: give a finite standard deviation >= 0"),
    (["hip_level", "--action-noise", "nan"], "--action-noise nan: give a finite standard deviation >= 0"),
    (["hip_level", "--start-noise", "-0.1"], "--start-noise -0.1: give a noise scale in [0, 0.5] rad, rad/s"),
    (["hip_level", "--start-noise", "9"], "--start-noise 9.0: give a noise scale in [0, 0.5] rad, rad/s"),
    (["hip_level", "--model", "worst"], "argument --model: invalid choice: 'worst'"),
    (["no_such_policy"], "no_such_policy: not a run directory and not one of"),
    (["/etc"], "/etc: not a run directory (no model.zip)"),
    ([""], "not a run directory (no model.zip)"),
    (["hip_level", "--battery", "../x"], "--battery '../x': a battery name is 1-64 letters, digits, '_' or '-'"),
    (["hip_level", "--battery", "nope"], "--battery nope: no such battery; committed: ['trunk_damping']"),
    (["trunk_damping", "--battery", "trunk_damping", "--condition", "nope"],
     "--condition nope: not in battery trunk_damping; conditions:"),
    (["hip_level", "--json", "/dev/full"], "--json /dev/full: not a regular file"),
    (["hip_level", "--rerun", "/tmp"], "--rerun /tmp: a folder; give a file name"),
    (["hip_level", "--plots", "/dev/null"], "--plots /dev/null: exists and is not a directory"),
    (["scripted", "--speed", "-1"], "--speed -1.0: give a commanded speed in (0, 5] m/s"),
    (["scripted", "--speed", "nan"], "--speed nan: give a commanded speed in (0, 5] m/s"),
    (["scripted", "--speed", "100"], "--speed 100.0: give a commanded speed in (0, 5] m/s"),
    (["passive", "--slope", "nan"], "--slope nan: give a slope in degrees within [-10, 10]"),
    (["passive", "--slope", "90"], "--slope 90.0: give a slope in degrees within [-10, 10]"),
    (["hip_level", "--reps", "0"], "--reps 0: give at least 100 bootstrap resamples"),
    (["best_fixed_damping", "--config", "/nonexistent.yaml"], "/nonexistent.yaml: no such config file"),
    (["hip_level", "--episodes", "1", "--unknown"], "unrecognized arguments: --unknown"),
]


@pytest.mark.parametrize("argv, fragment", EVALUATE_ROWS, ids=[" ".join(a) or "''" for a, _ in EVALUATE_ROWS])
def test_an_evaluation_argument_is_refused_in_one_line_before_any_episode(argv, fragment, capsys):
    from amputee_gym.training.evaluate import main

    with pytest.raises(SystemExit) as e:
        main(argv)
    said = (e.value.code if isinstance(e.value.code, str) else "") + capsys.readouterr().err
    assert e.value.code not in (0, None) and fragment in said, said
