"""Training and evaluation scripts, on tiny runs (the real runs are not tests)."""

import json
import math
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

#: every test here trains or evaluates a policy
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
TINY = {
    "name": "tiny", "env": {"model": "amputee_walker", "action_mode": "hip", "slope_deg": 2.25},
    "max_episode_steps": 100, "n_envs": 2, "seed": 3, "total_timesteps": 2048,
    "normalize": {"norm_obs": True, "norm_reward": True},
    "ppo": {"n_steps": 256, "batch_size": 128, "n_epochs": 2, "policy_kwargs": {"net_arch": [32, 32]}},
    "eval": {"freq_steps": 1024, "episodes": 2}, "checkpoint": {"freq_steps": 512},
}


def _config(tmp_path, **over):
    cfg = json.loads(json.dumps(TINY))
    cfg.update(over)
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return p


def _train(cfg, out, *extra, progress=False, **kw):
    flags = [] if progress else ["--no-progress"]
    return subprocess.run([sys.executable, str(ROOT / "train" / "ppo.py"), "--config", str(cfg), "--out", str(out),
                           *flags, *extra], capture_output=True, text=True, **kw)


def test_train_save_load_evaluate_smoke(tmp_path):
    out = tmp_path / "run"
    r = _train(_config(tmp_path), out, progress=True)  # the default command, progress bar included
    assert r.returncode == 0, r.stderr[-3000:]
    for name in ("model.zip", "vecnormalize.json", "learning_curve.png", "final_eval.json", "best_rollout.rrd",
                 "eval/evaluations.npz", "config.yaml"):
        assert (out / name).exists() and (out / name).stat().st_size > 0, name
    assert list((out / "monitor").glob("*.monitor.csv"))
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    (events,) = (out / "tensorboard").rglob("events.out.tfevents.*")  # read by TensorBoard's own reader
    acc = EventAccumulator(str(events.parent))
    acc.Reload()
    assert {"train/value_loss", "train/policy_gradient_loss"} <= set(acc.Tags()["scalars"])

    def no_constants(name):  # strict JSON: NaN and Infinity are not JSON
        raise AssertionError(f"final_eval.json holds {name}")

    res = json.loads((out / "final_eval.json").read_text(), parse_constant=no_constants)
    for k, v in res["summary"].items():
        if k == "gait":  # the gait lab's measures: null where a short episode defines none
            assert {"speed_m_s", "step_length_m"} <= set(v)
            continue
        assert (v is not None and math.isfinite(v)) or k in ("cot_mech_mean", "step_time_asymmetry_pct_mean"), k
    assert res["training"]["timesteps"] >= 2048
    ev = subprocess.run([sys.executable, str(ROOT / "train" / "evaluate.py"), str(out), "--episodes", "2"],
                        capture_output=True, text=True)
    assert ev.returncode == 0, ev.stderr[-2000:]
    assert "fall %" in ev.stdout and "run" in ev.stdout
    base = subprocess.run([sys.executable, str(ROOT / "train" / "evaluate.py"), "passive", "--episodes", "1",
                           "--config", str(_config(tmp_path))], capture_output=True, text=True)
    assert base.returncode == 0 and "passive" in base.stdout, base.stderr[-2000:]


def test_same_seed_same_first_evaluation(tmp_path):
    cfg = _config(tmp_path, total_timesteps=1024)
    runs = []
    for k in range(2):
        out = tmp_path / f"run{k}"
        r = _train(cfg, out)
        assert r.returncode == 0, r.stderr[-2000:]
        runs.append(np.load(out / "eval" / "evaluations.npz")["results"][0])
    assert np.array_equal(runs[0], runs[1])


def _wait_for_checkpoint(out, proc, timeout=240):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if list((out / "checkpoints").glob("ppo_*_steps.zip")):
            return True
        if proc.poll() is not None:
            return False
        time.sleep(0.5)
    return False


def test_sigint_saves_a_final_checkpoint_sigterm_keeps_the_last_and_resume_continues(tmp_path):
    from stable_baselines3 import PPO

    cfg = _config(tmp_path, total_timesteps=200_000)
    for sig in (signal.SIGINT, signal.SIGTERM):
        out = tmp_path / f"run_{sig.name}"
        proc = subprocess.Popen([sys.executable, str(ROOT / "train" / "ppo.py"), "--config", str(cfg), "--out",
                                 str(out), "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert _wait_for_checkpoint(out, proc), proc.communicate()[1][-2000:]
        time.sleep(2.0)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode in (130, 143), stderr[-2000:]
        cks = sorted((out / "checkpoints").glob("ppo_*_steps.zip"), key=lambda p: int(p.stem.split("_")[1]))
        last = PPO.load(str(cks[-1]), device="cpu")  # valid
        assert last.num_timesteps > 0
        if sig == signal.SIGINT:
            assert "saved a final checkpoint" in stdout
    # resume continues from the SIGINT run's last checkpoint and keeps the count
    out = tmp_path / "run_SIGINT"
    before = max(int(p.stem.split("_")[1]) for p in (out / "checkpoints").glob("ppo_*_steps.zip"))
    r = subprocess.run([sys.executable, str(ROOT / "train" / "ppo.py"), "--config", str(_config(
        tmp_path, total_timesteps=before + 1024)), "--resume", str(out), "--no-progress"], capture_output=True,
        text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "resuming" in r.stdout
    res = json.loads((out / "final_eval.json").read_text())
    assert res["training"]["timesteps"] >= before + 1024


def test_eval_env_replaces_env_arguments_for_evaluation(tmp_path):
    from amputee_gym.training import evaluate as ev
    from amputee_gym.training import ppo

    cfg_path = _config(tmp_path, env={**TINY["env"], "slope_deg": [0.0, 2.5]}, eval_env={"slope_deg": 0.0})
    cfg = ppo.load_config(cfg_path)
    assert ppo.eval_env_kwargs(cfg)["slope_deg"] == 0.0 and cfg["env"]["slope_deg"] == [0.0, 2.5]
    assert ev.evaluation_env_kwargs(cfg_path)["slope_deg"] == 0.0
    bad = _config(tmp_path, eval_env=[1, 2])
    try:
        ppo.load_config(bad)
    except SystemExit as exc:
        assert "eval_env is a mapping" in str(exc)
    else:
        raise AssertionError("a non-mapping eval_env was accepted")


def test_envs_per_worker_selects_the_grouped_vec_env(tmp_path):
    from amputee_gym.training import ppo

    from amputee_gym.env.grouped_vec_env import GroupedSubprocVecEnv

    cfg = ppo.load_config(_config(tmp_path, n_envs=4, envs_per_worker=2))
    venv = ppo.build_vec_env(cfg, None)
    try:
        assert isinstance(venv, GroupedSubprocVecEnv) and venv.n_workers == 2 and venv.num_envs == 4
        venv.seed(0)
        obs = venv.reset()
        obs2, rew, done, infos = venv.step(np.zeros((4, 1), dtype=np.float32))
        assert obs.shape == obs2.shape == (4, 18) and np.all(np.isfinite(rew)) and len(infos) == 4
    finally:
        venv.close()
    # each bad value is refused, with the field and the value named
    for field, bad in (("envs_per_worker", 0), ("pin_workers", "yes"), ("decision", "sometimes"),
                       ("controller", "pid")):
        with pytest.raises(SystemExit, match=re.escape(f"{field} = {bad!r}")):
            ppo.load_config(_config(tmp_path, **{field: bad}))


def test_batch_threads_trains_in_one_batched_vec_env(tmp_path):
    from amputee_gym.training import ppo

    from amputee_gym.env.batched_vec_env import BatchedVecEnv

    cfg = ppo.load_config(_config(tmp_path, n_envs=3, batch_threads=2))
    venv = ppo.build_vec_env(cfg, tmp_path / "run")
    try:
        assert isinstance(venv, BatchedVecEnv) and venv.threads == 2 and venv.num_envs == 3
        venv.seed(0)
        venv.reset()
        for _ in range(3):
            _, rew, _, infos = venv.step(np.zeros((3, 1), dtype=np.float32))
        assert np.all(np.isfinite(rew)) and [i["run_steps"] for i in infos] == [3, 3, 3]
        assert venv.batched_jobs >= 9
    finally:
        venv.close()
    # the monitor logs are written as with worker processes
    assert sorted(p.name for p in (tmp_path / "run" / "monitor").iterdir()) == [
        f"env_{i}.monitor.csv" for i in range(3)]
    for over, msg in (({"batch_threads": 0}, "batch_threads = 0 must be an integer in [1, 64]"),
                      ({"batch_threads": 2, "pin_workers": True}, "it does not go with pin_workers = True"),
                      ({"batch_threads": 2, "decision": "heel_strike"}, "it does not go with decision = 'heel_strike'")):
        with pytest.raises(SystemExit, match=re.escape(msg)):
            ppo.load_config(_config(tmp_path, **over))


def test_heel_strike_decisions_train_and_evaluate(tmp_path):
    """decision: heel_strike end to end: the wrapper in training, the held policy in the
    final evaluation; the monitor counts decisions, the evaluation control steps."""
    out = tmp_path / "steps"
    cfg = _config(tmp_path, decision="heel_strike", total_timesteps=128,
                  env={"model": "amputee_walker", "action_mode": "damping", "slope_deg": 2.25},
                  ppo={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [16]}},
                  eval={"freq_steps": 64, "episodes": 1}, checkpoint={"freq_steps": 64})
    r = _train(cfg, out)
    assert r.returncode == 0, r.stderr[-3000:]
    res = json.loads((out / "final_eval.json").read_text())
    ep = res["episodes"][0]
    # the evaluation runs at the control rate: 1000 control steps (train/evaluate.py's 20 s) or a fall
    assert ep["steps"] == 1000 or ep["fell"]
    lengths = []
    for f in (out / "monitor").glob("*.monitor.csv"):
        lengths += [int(line.split(",")[1]) for line in f.read_text().splitlines()[2:]]
    # a decision lasts a walking step (~0.4-0.8 s, 20-40 control steps): an episode of at most
    # 100 control steps holds few decisions
    assert lengths and max(lengths) <= 10


def test_hip_swing_controller_trains_and_evaluates(tmp_path):
    """controller: hip_swing with per-step decisions, end to end."""
    out = tmp_path / "swing"
    cfg = _config(tmp_path, decision="heel_strike", controller="hip_swing", total_timesteps=64,
                  env={"model": "amputee_walker", "action_mode": "hip+damping", "slope_deg": 2.25},
                  ppo={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "policy_kwargs": {"net_arch": [16]}},
                  eval={"freq_steps": 64, "episodes": 1}, checkpoint={"freq_steps": 64})
    r = _train(cfg, out)
    assert r.returncode == 0, r.stderr[-3000:]
    ep = json.loads((out / "final_eval.json").read_text())["episodes"][0]
    assert ep["steps"] == 1000 or ep["fell"]
    assert math.isfinite(ep["distance_m"]) and ep["distance_m"] > 0


def test_the_trunk_damping_config_trains_and_evaluates(tmp_path):
    """configs/train/trunk_damping.yaml's env (AmputeeWalkTrunk-v1 through ``id``: the
    scripted person, knee sensors, drawn terrain, pushes and randomisation), trained a
    few hundred steps: the run folder is whole and evaluate.py reads it, in the trunk env."""
    cfg = yaml.safe_load((ROOT / "configs" / "train" / "trunk_damping.yaml").read_text())
    cfg.update(total_timesteps=512, n_envs=2, envs_per_worker=2, max_episode_steps=100,
               eval={"freq_steps": 256, "episodes": 1}, checkpoint={"freq_steps": 256})
    cfg["ppo"].update(n_steps=128, n_epochs=1)
    path = tmp_path / "trunk.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "run"
    r = _train(path, out)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-3000:]
    res = json.loads((out / "final_eval.json").read_text())
    assert res["summary"]["episodes"] >= 1 and res["summary"]["distance_m_mean"] > 0.5
    ev = subprocess.run([sys.executable, str(ROOT / "train" / "evaluate.py"), str(out), "--episodes", "2",
                         "--seconds", "2"], capture_output=True, text=True)
    assert ev.returncode == 0, ev.stderr[-2000:]
    assert "fall %" in ev.stdout
    # the model chosen on held-out seeds, then judged on a battery's condition
    sel = subprocess.run([sys.executable, str(ROOT / "train" / "select_model.py"), str(out), "--episodes", "1"],
                         capture_output=True, text=True)
    assert sel.returncode == 0, sel.stderr[-2000:]
    chosen = json.loads((out / "selected" / "selection.json").read_text())
    labels = [c["candidate"] for c in chosen["candidates"]]
    assert labels[-1] == "last" and "checkpoint 256" in labels and chosen["seeds"] == [20000, 20000]
    assert chosen["selected"] in chosen["candidates"] and chosen["by"] == "distance"
    # by return: the fewest falls, then the highest mean return of the rows it recorded
    sel = subprocess.run([sys.executable, str(ROOT / "train" / "select_model.py"), str(out), "--episodes", "1",
                          "--by", "return"], capture_output=True, text=True)
    assert sel.returncode == 0, sel.stderr[-2000:]
    chosen = json.loads((out / "selected" / "selection.json").read_text())
    assert chosen["by"] == "return"
    assert chosen["selected"] == min(chosen["candidates"], key=lambda c: (c["falls"], -c["return"]))
    assert (out / "selected" / "model.zip").is_file() and (out / "selected" / "vecnormalize.json").is_file()
    bj = tmp_path / "battery.json"
    bt = subprocess.run([sys.executable, str(ROOT / "train" / "evaluate.py"), str(out), "--battery", "trunk_damping",
                         "--model", "selected", "--episodes", "1", "--condition", "push", "--json", str(bj)],
                        capture_output=True, text=True)
    assert bt.returncode == 0, bt.stderr[-2000:]
    res = json.loads(bj.read_text())
    assert res["model"] == "selected/model.zip" and list(res["conditions"]) == ["push"]
    assert res["conditions"]["push"]["episodes"] == 1


def test_a_total_short_of_a_rollout_is_said_and_trains_one_rollout(tmp_path):
    out = tmp_path / "run"
    r = _train(_config(tmp_path), out, "--total-timesteps", "1", "--no-tensorboard")
    assert r.returncode == 0, r.stderr[-3000:]
    rollout = TINY["ppo"]["n_steps"] * TINY["n_envs"]
    assert f"PPO trains whole rollouts of n_steps x n_envs = {rollout} timesteps, so this run trains {rollout}" \
        in r.stdout
    assert json.loads((out / "final_eval.json").read_text())["training"]["timesteps"] == rollout
    assert not (out / "tensorboard").exists()
