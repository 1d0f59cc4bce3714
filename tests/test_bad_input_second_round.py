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


def _assert_refused(main, argv: list[str], fragment: str, capsys) -> None:
    """``main(argv)`` ends the program with a non-zero status and one line that holds
    ``fragment`` (in the exit's message or on stderr)."""
    with pytest.raises(SystemExit) as e:
        main(argv)
    said = (e.value.code if isinstance(e.value.code, str) else "") + capsys.readouterr().err
    assert e.value.code not in (0, None) and fragment in said, said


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
    (["hip_level", "--battery", "nope"], "--battery nope: no such battery; committed: ['reflex_damping', 'trunk_damping']"),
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

    _assert_refused(main, argv, fragment, capsys)


# ---- (7) the training command's arguments: refused before any training -----------------------
HIP = str(ROOT / "configs" / "train" / "hip_level.yaml")
TRUNK = str(ROOT / "configs" / "train" / "trunk_person.yaml")
TRAIN_ROWS = [
    (["--config", HIP, "--total-timesteps", "0"], "--total-timesteps 0: give a number of timesteps >= 1"),
    (["--config", HIP, "--total-timesteps", "-5"], "--total-timesteps -5: give a number of timesteps >= 1"),
    (["--config", HIP, "--total-timesteps", "1e11"], "argument --total-timesteps: invalid int value: '1e11'"),
    (["--config", "/nonexistent.yaml"], "/nonexistent.yaml: no such config file"),
    (["--config", "/dev/zero"], "/dev/zero: is not a regular file (a directory or a device); give a training config"),
    (["--config", "/etc"], "/etc: a folder, not a config file"),
    ([], "give --config CONFIG to train a run, or --resume RUN to continue one"),
    (["--resume", "/nonexistent_run"], "--resume /nonexistent_run: no such run folder"),
    (["--resume", "/etc"], "--resume /etc: no config.yaml there; not a run folder of train/ppo.py"),
    (["--resume", ""], "give --config CONFIG to train a run, or --resume RUN to continue one"),
    (["--config", HIP, "--out", "/dev/null"], "/dev/null: a file, not a run folder; give another --out"),
    (["--config", HIP, "--out", "/proc/x"], "--out /proc/x: cannot make /proc/x"),
    (["--config", HIP, "--out", "/proc/x/y/z"], "--out /proc/x/y/z: cannot make /proc/x"),
    (["--config", HIP, "--out", "/etc"], "/etc: the run folder exists and is not empty"),
    (["--config", HIP, "--out", "/etc", "--overwrite"],
     "--overwrite /etc: the folder holds no run (no config.yaml, checkpoints/ or monitor/); it is not cleared"),
    (["--config", HIP, "--resume", "/tmp", "--init-from", "/tmp"], "--resume /tmp and --init-from exclude each other"),
    (["--config", HIP, "--init-from", "/nonexistent"], "--init-from /nonexistent: no model.zip there"),
    (["--config", HIP, "--init-from", "/etc"], "--init-from /etc: no model.zip there"),
    (["--config", HIP, "--set", "env.x=1"], "unrecognized arguments: --set env.x=1"),
    (["--config", HIP, "--bogus"], "unrecognized arguments: --bogus"),
    (["--config", str(ROOT / "README.md")], "README.md: not valid YAML"),
    (["--config", str(ROOT / "amputee_gym" / "models" / "amputee_walker.yaml")], "amputee_walker.yaml: unknown field(s)"),
]


@pytest.mark.parametrize("argv, fragment", TRAIN_ROWS, ids=[" ".join(a).replace(str(ROOT), "") or "''" for a, _ in TRAIN_ROWS])
def test_a_training_argument_is_refused_in_one_line_before_any_training(argv, fragment, tmp_path, monkeypatch, capsys):
    from amputee_gym.training.ppo import main

    monkeypatch.chdir(tmp_path)
    _assert_refused(main, argv, fragment, capsys)
    assert not (tmp_path / "runs").exists()


# ---- (8) the sweep command's arguments: refused before Ray starts ----------------------------
SWEEP_ROWS = [
    (["--config", HIP, "--seeds", "0"], "--seeds 0: give a number of seeds in [1, 10000]"),
    (["--config", HIP, "--seeds", "-1"], "--seeds -1: give a number of seeds in [1, 10000]"),
    (["--config", HIP, "--seeds", "10000000"], "--seeds 10000000: give a number of seeds in [1, 10000]"),
    (["--config", HIP, "--seeds", "x"], "argument --seeds: invalid int value: 'x'"),
    (["--config", HIP, "--num-cpus", "0"], "--num-cpus 0: give at least one CPU, and at most"),
    (["--config", HIP, "--num-cpus", "-2"], "--num-cpus -2: give at least one CPU, and at most"),
    (["--config", HIP, "--num-cpus", "100000"], "--num-cpus 100000: give at least one CPU, and at most"),
    (["--config", HIP, "--total-timesteps", "0"], "--total-timesteps 0: give a number of timesteps >= 1"),
    (["--config", HIP, "--total-timesteps", "-1"], "--total-timesteps -1: give a number of timesteps >= 1"),
    (["--config", HIP, "--trials", "5"], "--trials is the size of a search; give --search optuna"),
    (["--config", HIP, "--search", "optuna", "--trials", "0"], "--search optuna needs --trials N (N >= 1)"),
    (["--config", HIP, "--search", "optuna"], "--search optuna needs --trials N (N >= 1)"),
    (["--config", HIP, "--search", "optuna", "--trials", "3"], "--search optuna needs at least one --set"),
    (["--config", HIP, "--search", "optuna", "--trials", "3", "--seeds", "2", "--set", "ppo.learning_rate=1e-4..1e-3"],
     "--search optuna trains one seed per trial"),
    (["--config", HIP, "--set", "nokey"], "--set 'nokey': give KEY=V1,V2,..."),
    (["--config", HIP, "--set", "env.bogus=1,2"], "--set env.bogus: env.bogus is not an argument of AmputeeWalk-v1"),
    (["--config", HIP, "--set", "env.slope_deg="], "--set 'env.slope_deg=': give KEY=V1,V2,..."),
    (["--config", HIP, "--set", "env.slope_deg=nan"], "must be a number of degrees"),
    (["--config", HIP, "--set", "env.slope_deg=1,1"], "--set 'env.slope_deg=1,1': the value 1 is given twice"),
    (["--config", HIP, "--set", "env.slope_deg=1", "--set", "env.slope_deg=2"], "--set env.slope_deg: given twice"),
    (["--config", HIP, "--set", "seed=1,2"], "--set seed: the seeds are the sweep's: give --seeds K"),
    (["--config", HIP, "--set", "total_timesteps=-1"], "total_timesteps = -1 must be an integer in [1, 1000000000000]"),
    (["--config", HIP, "--set", "n_envs=100000"], "n_envs = 100000 must be an integer in [1, 1024]"),
    (["--config", HIP, "--set", "ppo.learning_rate=-1"], "ppo.learning_rate = -1 must be a number > 0"),
    (["--config", HIP, "--set", "env.max_hip_torque=1e308"], "--set env.max_hip_torque="),
    (["--config", HIP, "--metric", "bogus"], "argument --metric: invalid choice: 'bogus'"),
    (["--config", HIP, "--out", "/dev/null"], "/dev/null: exists and is not a sweep folder (no sweep.json)"),
    (["--config", HIP, "--out", "/etc"], "/etc: exists and is not a sweep folder (no sweep.json)"),
    (["--config", HIP, "--address", "nonsense"], "--address 'nonsense': give HOST:PORT (or ray://HOST:PORT)"),
    (["--config", HIP, "--address", "host:99999"], "--address 'host:99999': give HOST:PORT"),
    (["--config", HIP, "--address", "host:"], "--address 'host:': give HOST:PORT"),
    (["--config", HIP, "--address", ":6379"], "--address ':6379': give HOST:PORT"),
    (["--config", HIP, "--address", "http://h:1"], "the scheme 'http' is not Ray's"),
    (["--config", HIP, "--address", "a b:1"], "--address 'a b:1': give HOST:PORT"),
    (["--config", HIP, "--address", "127.0.0.1:1"],
     "--address 127.0.0.1:1: no Ray cluster answers at 127.0.0.1:1 (Connection refused, after at most 10 s)"),
    (["--config", HIP, "--address", "no-such-host.invalid:6379"], "no Ray cluster answers at no-such-host.invalid:6379"),
    (["--config", HIP, "--address", "127.0.0.1:1", "--num-cpus", "2"], "--num-cpus and --ray-temp-dir size a local Ray"),
    (["--config", HIP, "--ray-temp-dir", "/dev/null"], "--ray-temp-dir /dev/null: exists and is not a folder"),
    (["--config", HIP, "--ray-temp-dir", "/proc/x"], "--ray-temp-dir /proc/x: cannot make /proc/x"),
    (["--config", HIP, "--node-ip-address", "not-an-ip"], "--node-ip-address 'not-an-ip': not an IP address"),
    (["--config", "/nonexistent.yaml"], "/nonexistent.yaml: no such config file"),
    (["--config", TRUNK, "--set", "env.target_speed_m_s=-1"], "env.target_speed_m_s"),
    (["--config", TRUNK, "--set", "env.residual_fraction=5"], "env.residual_fraction"),
    (["--seeds", "2"], "the following arguments are required: --config"),
]


@pytest.mark.parametrize("argv, fragment", SWEEP_ROWS, ids=[" ".join(a).replace(str(ROOT), "") for a, _ in SWEEP_ROWS])
def test_a_sweep_argument_is_refused_in_one_line_before_ray_starts(argv, fragment, tmp_path, monkeypatch, capsys):
    import sys

    from amputee_gym.training.sweep import main

    monkeypatch.chdir(tmp_path)
    _assert_refused(main, argv, fragment, capsys)
    assert not (tmp_path / "runs").exists()
    assert "ray" not in sys.modules or not sys.modules["ray"].is_initialized()


def test_a_port_that_answers_but_not_as_ray_ends_the_sweep_in_one_line_within_a_bound(tmp_path, monkeypatch):
    """An ``--address`` whose port accepts connections and says nothing (Ray itself would
    wait on it for minutes): the sweep stops within the check's bound, with one line."""
    import socket
    import time

    from amputee_gym.training import sweep

    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    port = listener.getsockname()[1]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sweep, "ADDRESS_TIMEOUT_S", 1.0)
    t0 = time.monotonic()
    try:
        with pytest.raises(SystemExit) as e:
            sweep.check_reachable(f"127.0.0.1:{port}", timeout_s=1.0)
    finally:
        listener.close()
    assert f"--address 127.0.0.1:{port}: the port answers, but not as a Ray cluster's does" in str(e.value.code)
    assert time.monotonic() - t0 < 10


@pytest.mark.slow
def test_a_ray_head_on_loopback_passes_the_address_check(tmp_path):
    """The check's other side: the port of a running Ray head answers as a gRPC server."""
    import os
    import subprocess
    import sys

    from amputee_gym.training import sweep

    env = dict(os.environ, RAY_USAGE_STATS_ENABLED="0", RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0")
    code = ("import ray, sys; ray.init(address='local', num_cpus=1, include_dashboard=False, "
            "_node_ip_address='127.0.0.1'); print(ray.get_runtime_context().gcs_address, flush=True); "
            "sys.stdin.read()")
    proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env=env, cwd=tmp_path)
    try:
        address = proc.stdout.readline().strip()
        sweep.check_reachable(address, timeout_s=10.0)
    finally:
        proc.stdin.close()
        proc.wait(timeout=60)


# ---- (9) a sweep folder's definition: refused by every command that reads it -----------------
def _definition(**change) -> dict:
    d = {"config": "configs/train/hip_level.yaml", "base": {"name": "hip_level"}, "seeds": [0, 1], "set": {},
         "mode": "grid", "command": ["sweep.py"], "points": [{"index": 0, "set": {}, "label": "base config"}],
         "trials": [{"name": f"p0_seed{k}", "point": 0, "seed": k, "set": {}, "cpus": 2} for k in (0, 1)]}
    for k, v in change.items():
        if k.startswith("trial0_"):
            d["trials"][0][k[7:]] = v
        elif v is None:
            d.pop(k)
        else:
            d[k] = v
    return d


SWEEP_FILES = {
    "null": ("null", "not a sweep's definition (not a mapping)"),
    "list": ("[]", "not a sweep's definition (not a mapping)"),
    "not-json": ("{not json", "unreadable (Expecting property name"),
    "deep": ("[" * 100_000 + "]" * 100_000, "unreadable (nested too deep)"),
    "mode": (json.dumps(_definition(mode="bogus")), "mode 'bogus', not 'grid' or 'optuna'"),
    "mode-null": (json.dumps(_definition(mode=None) | {"mode": None}), "mode None, not 'grid' or 'optuna'"),
    "no-base": (json.dumps(_definition(base=None)), "not a sweep's definition (KeyError: 'base')"),
    "no-trials": (json.dumps(_definition(trials=None)), "not a sweep's definition (KeyError: 'trials')"),
    "trials-mapping": (json.dumps(_definition(trials={"a": 1})), "(TypeError: trials is not a list)"),
    "base-string": (json.dumps(_definition(base="x")), "not a sweep's definition (TypeError"),
    "dotdot": (json.dumps(_definition(trial0_name="../../x")), "trial name '../../x' is not a folder name of the sweep"),
    "absolute": (json.dumps(_definition(trial0_name="/tmp/evil")), "trial name '/tmp/evil' is not a folder name"),
    "empty-name": (json.dumps(_definition(trial0_name="")), "trial name '' is not a folder name of the sweep"),
    "name-number": (json.dumps(_definition(trial0_name=7)), "trial name 7 is not a folder name of the sweep"),
    "seed": (json.dumps(_definition(trial0_seed="x")), "(ValueError: invalid literal for int()"),
    "twice": (json.dumps(_definition(trial0_name="p0_seed1")), "trial name(s) ['p0_seed1'] given twice"),
    "point": (json.dumps(_definition(trial0_point=9)), "not a sweep's definition (KeyError: 9)"),
}
SWEEP_FILE_ROWS = [(cmd, case) for case in SWEEP_FILES for cmd in ("evaluate", "select")] + \
    [("sweep", case) for case in ("null", "list", "not-json", "deep", "mode")]


@pytest.mark.parametrize("command, case", SWEEP_FILE_ROWS, ids=[f"{c}-{k}" for c, k in SWEEP_FILE_ROWS])
def test_a_broken_sweep_definition_is_refused_in_one_line_and_nothing_is_written(command, case, tmp_path, capsys):
    text, fragment = SWEEP_FILES[case]
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "sweep.json").write_text(text)
    if command == "evaluate":
        from amputee_gym.training.evaluate import main
        argv = [str(sweep)]
    elif command == "select":
        from amputee_gym.training.select_model import main
        argv = [str(sweep)]
    else:
        from amputee_gym.training.sweep import main
        argv = ["--config", HIP, "--out", str(sweep)]
    _assert_refused(main, argv, fragment, capsys)
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["sweep", "sweep.json"]
    assert (sweep / "sweep.json").read_text() == text


# ---- (10) model selection and the converter ------------------------------------------------
SELECT_ROWS = [
    (["/nonexistent"], "/nonexistent: not a run directory"),
    (["/etc"], "/etc: not a run directory (no model.zip)"),
    (["/tmp", "--episodes", "0"], "--episodes 0: give a number of episodes in [1, 10000]"),
    (["/tmp", "--episodes", "100000000"], "--episodes 100000000: give a number of episodes in [1, 10000]"),
    (["/tmp", "--seed", "-1"], "--seed -1: give a seed in [0, 2^31 - episodes)"),
    (["/tmp", "--seed", "2147483647"], "--seed 2147483647: give a seed in [0, 2^31 - episodes)"),
    (["/tmp", "--by", "bogus"], "argument --by: invalid choice: 'bogus'"),
    ([], "the following arguments are required: run"),
]
CONVERTER_ROWS = [(["/nonexistent"], "/nonexistent: not a folder"), (["/etc"], "/etc: no vecnormalize.pkl to convert")]


@pytest.mark.parametrize("command, argv, fragment", [("select", *r) for r in SELECT_ROWS] +
                         [("convert", *r) for r in CONVERTER_ROWS],
                         ids=[f"select {' '.join(a)}" for a, _ in SELECT_ROWS] +
                             [f"convert {' '.join(a)}" for a, _ in CONVERTER_ROWS])
def test_a_selection_or_conversion_argument_is_refused_in_one_line(command, argv, fragment, capsys):
    if command == "select":
        from amputee_gym.training.select_model import main
    else:
        from amputee_gym.training.policy_files import main
    _assert_refused(main, argv, fragment, capsys)


# ---- (11) the amputee-gym command's arguments ------------------------------------------------
CLI_ROWS = [
    (["passive", "--slope", "nan"], "--slope 'nan': must be a finite number"),
    (["passive", "--slope", "inf"], "--slope 'inf': must be a finite number"),
    (["passive", "--steps", "0"], "--steps 0: give a number of heel strikes in [1, 100000]"),
    (["passive", "--steps", "1e9"], "--steps '1e9': not a whole number"),
    (["passive", "--steps", "1000000"], "--steps 1000000: give a number of heel strikes in [1, 100000]"),
    (["passive", "--duration", "-1"], "--duration -1: give a duration in (0, 3600] s"),
    (["passive", "--duration", "1e300"], "--duration 1e300: give a duration in (0, 3600] s"),
    (["passive", "--dt", "0"], "--dt 0: the time step must lie in [1e-05, 0.01] s"),
    (["passive", "--dt", "1"], "--dt 1: the time step must lie in [1e-05, 0.01] s"),
    (["passive", "--dt", "nan"], "--dt 'nan': must be a finite number"),
    (["passive", "nosuchmodel"], "model 'nosuchmodel': no such file, and not a shipped model"),
    (["passive", "/etc/passwd"], "/etc/passwd: is not a model file: model files end in .yaml or .yml"),
    (["passive", "../no_such_folder/m.yaml"], "../no_such_folder/m.yaml"),
    (["passive", "/dev/zero"], "/dev/zero: is not a model file: model files end in .yaml or .yml"),
    (["passive", "amputee_walker_muscle"], "model 'amputee_walker_muscle' has no feet; passive walking needs a walker"),
    (["passive", "--json", "/dev/full"], "--json /dev/full: is not a regular file (a device, a pipe or a socket)"),
    (["passive", "--json", "/etc"], "--json /etc: is a directory; give a file name"),
    (["passive", "--rerun", "/tmp"], "--rerun /tmp: is a directory; give a file name"),
    (["passive", "--rerun", "/dev/full"], "--rerun /dev/full: is not a regular file"),
    (["passive", "--plots", "/dev/null"], "--plots /dev/null: exists and is not a directory"),
    (["bogus"], "argument command: invalid choice: 'bogus'"),
    (["bench", "--seconds", "0"], "--seconds 0: give wall seconds per case in (0, 600]"),
    (["bench", "--seconds", "nan"], "--seconds 'nan': must be a finite number"),
    (["bench", "--case", "nope"], "--case: options of the interleaved bench; add --interleave"),
    (["bench", "--rounds", "0"], "--rounds 0: give a whole number in [1, 1000]"),
    (["bench", "--warmup-steps", "-1"], "--warmup-steps -1: give a whole number in [0, 100000]"),
    (["bench", "--slice", "0"], "--slice 0: give wall seconds per slice in [0.05, 10]"),
    (["bench", "--baseline-tree", "/nonexistent"], "--baseline-tree: options of the interleaved bench; add --interleave"),
]


@pytest.mark.parametrize("argv, fragment", CLI_ROWS, ids=[" ".join(a) for a, _ in CLI_ROWS])
def test_an_amputee_gym_argument_is_refused_in_one_line(argv, fragment, capsys):
    from amputee_gym.cli import main

    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    said = capsys.readouterr().err
    assert code not in (0, None) and fragment in said and "Traceback" not in said, said


# ---- (12) a restored state that does not match the env -------------------------------------
STATE_ROWS = [
    ("trunk", {"action_mode": "damping", "observation": "knee_sensors"}, {"action_mode": "damping"},
     "made under observation="),
    ("trunk", {"action_mode": "damping"}, {"action_mode": "body"}, "made under action_mode='damping'"),
    ("trunk", {"action_mode": "damping", "sensing": {"latency_steps": 1}}, {"action_mode": "damping"},
     "made under sensing={'latency_steps': 1}"),
    ("trunk", {"action_mode": "damping", "randomize": {"body_mass_kg": [70, 80]}}, {"action_mode": "damping"},
     "made under randomize="),
    ("trunk", {"action_mode": "damping", "push": 30.0}, {"action_mode": "damping"}, "made under push=30.0"),
    ("trunk", {"action_mode": "damping", "target_speed_m_s": 0.9}, {"action_mode": "damping"},
     "made under target_speed_m_s=0.9"),
    ("source", {"action_mode": "hip"}, {"action_mode": "hip", "slope_deg": 2.0}, "made under slope_deg="),
    ("source", {"action_mode": "hip"}, {"action_mode": "damping"}, "made under action_mode='hip'"),
]


@pytest.mark.parametrize("kind, made, given, fragment", STATE_ROWS,
                         ids=[f"{k}-{sorted(set(m) ^ set(g) or set(m))}" for k, m, g, _ in STATE_ROWS])
def test_a_state_made_under_other_arguments_is_refused_naming_the_first(kind, made, given, fragment):
    if kind == "trunk":
        from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv as Env
    else:
        from amputee_gym.env.amputee_walk import AmputeeWalkEnv as Env
    a, b = Env(**made), Env(**given)
    a.reset(seed=0)
    b.reset(seed=0)
    with pytest.raises(ValueError) as e:
        b.set_state(a.get_state())
    assert "set_state" in str(e.value) and fragment in str(e.value), str(e.value)
