"""Hostile and careless input to train/ppo.py and train/evaluate.py: signals, resumes and
re-runs keep a run's history whole; every mistake is refused in one line before anything
is written."""

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PPO_SCRIPT = ROOT / "train" / "ppo.py"
EVAL_SCRIPT = ROOT / "train" / "evaluate.py"
from amputee_gym.training import ppo
from amputee_gym.training import run_folder

TINY = {
    "name": "tiny", "env": {"model": "amputee_walker", "action_mode": "hip", "slope_deg": 2.25},
    "max_episode_steps": 100, "n_envs": 2, "seed": 3, "total_timesteps": 256,
    "normalize": {"norm_obs": True, "norm_reward": True},
    "ppo": {"n_steps": 128, "batch_size": 128, "n_epochs": 1, "policy_kwargs": {"net_arch": [16, 16]}},
    "eval": {"freq_steps": 256, "episodes": 2}, "checkpoint": {"freq_steps": 256},
}
TRACEBACK = "Traceback (most recent call last)"


def _cfg(**over) -> dict:
    cfg = json.loads(json.dumps(TINY))
    cfg.update(over)
    return cfg


def _write(path: Path, cfg: dict) -> Path:
    path.write_text(yaml.safe_dump(cfg))
    return path


def _run(script: Path, *args, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(script), *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def _start(*args, log: Path) -> subprocess.Popen:
    """The trainer in its own process group (as a shell job is), its output to ``log``."""
    f = open(log, "w")
    return subprocess.Popen([sys.executable, str(PPO_SCRIPT), *map(str, args), "--no-progress"], stdout=f,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)


def _wait(pred, proc: subprocess.Popen, log: Path, timeout: float = 240) -> None:
    t0 = time.time()
    while time.time() - t0 < timeout:
        if pred():
            return
        if proc.poll() is not None:
            raise AssertionError(f"the trainer ended early ({proc.returncode}):\n{log.read_text()[-3000:]}")
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)
    raise AssertionError(f"timed out:\n{log.read_text()[-3000:]}")


def _stop(proc: subprocess.Popen, sig: signal.Signals, log: Path) -> str:
    os.killpg(proc.pid, sig)  # the whole group: trainer, workers, forkserver
    proc.wait(timeout=120)
    return log.read_text()


def _history(out: Path, name: str = "evaluations.npz") -> dict:
    return run_folder.load_history(out / "eval" / name)


def _monitor(path: Path) -> tuple[list[str], list[list[str]]]:
    lines = path.read_text().splitlines()
    assert lines[0].startswith("#{")
    return lines[1].split(","), list(csv.reader(lines[2:]))


def _zip_timesteps(path: Path) -> int:
    with zipfile.ZipFile(path) as z:
        return int(json.loads(z.read("data"))["num_timesteps"])


# --------------------------------------------------------------------------- the history


@pytest.mark.slow
def test_sigint_sigterm_and_resumes_keep_the_whole_history(tmp_path):
    """Train, SIGINT after three evaluations, resume, SIGTERM the process group, resume to
    the end: every evaluation and every monitor episode is there once, in order; the
    best model is the best evaluation's; the timestep count continues."""
    cfg_path = _write(tmp_path / "hist.yaml", _cfg(total_timesteps=6144, checkpoint={"freq_steps": 512}))
    out = tmp_path / "run"
    log = tmp_path / "log1.txt"

    # 1: SIGINT once three evaluations are in: a final checkpoint where it stops
    proc = _start("--config", cfg_path, "--out", out, log=log)
    _wait(lambda: len(_history(out)["timesteps"]) >= 3, proc, log)
    text = _stop(proc, signal.SIGINT, log)
    assert proc.returncode == 130, text[-3000:]
    assert "saved a final checkpoint" in text and TRACEBACK not in text
    h1 = _history(out)
    t1 = run_folder.last_checkpoint(out)[2]
    assert h1["timesteps"][-1] <= t1
    best1 = json.loads((out / "best" / "best.json").read_text())
    config_bytes = (out / "config.yaml").read_bytes()
    rows1 = {f.name: _monitor(f)[1] for f in (out / "monitor").glob("*.monitor.csv")}

    # 2: resume with the run's own config; SIGTERM the group two evaluations and a checkpoint later, at best
    # with an evaluation after that checkpoint (which the next process does again)
    log = tmp_path / "log2.txt"
    proc = _start("--resume", out, log=log)

    def later() -> bool:
        t = _history(out)["timesteps"]
        ck = run_folder.last_checkpoint(out)[2]
        return ck > t1 and len(t) >= len(h1["timesteps"]) + 2 and t[-1] > ck

    _wait(later, proc, log)
    text = _stop(proc, signal.SIGTERM, log)
    assert proc.returncode == 143, text[-3000:]
    assert f"resuming {out / 'checkpoints' / f'ppo_{t1}_steps.zip'} at {t1} timesteps" in text
    assert "the last checkpoint is intact" in text
    for bad in (TRACEBACK, "BrokenPipeError", "ConnectionResetError", "EOFError"):
        assert bad not in text, text[-3000:]
    h2 = _history(out)
    t2 = run_folder.last_checkpoint(out)[2]
    assert t2 > t1 and run_folder.zip_problem(out / "checkpoints" / f"ppo_{t2}_steps.zip") is None
    best2 = json.loads((out / "best" / "best.json").read_text())

    # 3: resume to the end, with the same config named
    log = tmp_path / "log3.txt"
    proc = _start("--resume", out, "--config", cfg_path, log=log)
    proc.wait(timeout=300)
    text = log.read_text()
    assert proc.returncode == 0, text[-3000:]
    assert f"at {t2} timesteps" in text and TRACEBACK not in text
    assert (out / "config.yaml").read_bytes() == config_bytes

    final = json.loads((out / "final_eval.json").read_text())
    steps = final["training"]["timesteps"]
    assert steps >= 6144 and _zip_timesteps(out / "model.zip") == steps

    # every evaluation on the 256-timestep grid, once and in order; the earlier processes' kept as they were
    h = _history(out)
    assert h["timesteps"] == list(range(256, steps + 1, 256))
    assert np.asarray(h["results"]).shape == np.asarray(h["ep_lengths"]).shape == (len(h["timesteps"]), 2)
    n1 = len(h1["timesteps"])
    assert h["timesteps"][:n1] == h1["timesteps"] and h["results"][:n1] == h1["results"]
    kept2 = [i for i, t in enumerate(h2["timesteps"]) if t <= t2]
    assert [h["results"][i] for i in kept2] == [h2["results"][i] for i in kept2]
    # the evaluations after the SIGTERM's last checkpoint, which the last process did again, are set aside
    sup = _history(out, "superseded.npz")
    assert sup["timesteps"] == [t for t in h2["timesteps"] if t > t2]
    assert sup["results"] == [r for t, r in zip(h2["timesteps"], h2["results"]) if t > t2]

    # every episode of every process in each env's monitor log, covering the run's timesteps
    per_env = steps // 2
    for f in sorted((out / "monitor").glob("*.monitor.csv")):
        columns, rows = _monitor(f)
        assert columns == ["r", "l", "t", "distance_m", "run_steps"]
        assert rows[:len(rows1[f.name])] == rows1[f.name]  # the first process's episodes, as it wrote them
        ends = [int(r[4]) for r in rows]
        lengths = [int(r[1]) for r in rows]
        starts = [e - n for e, n in zip(ends, lengths)]
        assert starts[0] == 0
        gaps = [s - e for s, e in zip(starts[1:], ends[:-1])]
        # contiguous within a process; a resume loses the one episode in progress at its checkpoint
        assert min(gaps) >= 0 and sum(g > 0 for g in gaps) <= 2 and max(gaps) < 100, gaps
        assert 0 <= per_env - ends[-1] < 100
        assert per_env - 3 * 100 < sum(lengths) <= per_env
        times = [float(r[2]) for r in rows]
        assert times == sorted(times)  # episode times count from the log's start through every process
        sup_rows = f.with_name(f.name.replace(".monitor.csv", ".superseded.csv"))
        if sup_rows.exists():
            assert all(int(r[4]) > t2 // 2 for r in _monitor(sup_rows)[1])

    # the best model: the highest mean evaluation return seen, never replaced by a worse one
    best = json.loads((out / "best" / "best.json").read_text())
    seen = [(t, float(np.mean(r))) for t, r in zip(h["timesteps"] + sup["timesteps"], h["results"] + sup["results"])]
    assert best["mean_reward"] == max(m for _, m in seen)
    assert (best["timesteps"], best["mean_reward"]) in seen
    assert _zip_timesteps(out / "best" / "best_model.zip") == best["timesteps"]
    assert (out / "best" / "vecnormalize.json").exists()
    assert best1["mean_reward"] <= best2["mean_reward"] <= best["mean_reward"]
    assert final["model"]["path"] == "best/best_model.zip" and final["model"]["timesteps"] == best["timesteps"]


@pytest.mark.slow
def test_sigterm_to_the_group_with_grouped_workers_stops_cleanly(tmp_path):
    cfg_path = _write(tmp_path / "g.yaml", _cfg(total_timesteps=100_000, envs_per_worker=2))
    out = tmp_path / "run"
    log = tmp_path / "log.txt"
    proc = _start("--config", cfg_path, "--out", out, log=log)
    _wait(lambda: run_folder.last_checkpoint(out) is not None, proc, log)
    time.sleep(1.0)
    text = _stop(proc, signal.SIGTERM, log)
    assert proc.returncode == 143, text[-3000:]
    assert TRACEBACK not in text and "BrokenPipeError" not in text
    assert run_folder.zip_problem(run_folder.last_checkpoint(out)[0]) is None


@pytest.mark.slow
def test_sigint_during_the_final_evaluation_stops_it(tmp_path):
    # no evaluation in training (its frequency is past the total), 300 episodes in the final one
    cfg_path = _write(tmp_path / "f.yaml", _cfg(eval={"freq_steps": 10_000, "episodes": 300}))
    out = tmp_path / "run"
    log = tmp_path / "log.txt"
    proc = _start("--config", cfg_path, "--out", out, log=log)
    _wait(lambda: "final evaluation of" in log.read_text(), proc, log)
    time.sleep(0.5)
    t0 = time.time()
    text = _stop(proc, signal.SIGINT, log)
    assert proc.returncode == 130, text[-3000:]
    assert time.time() - t0 < 30
    assert "the final evaluation was skipped" in text and f"python train/evaluate.py {out}" in text
    assert TRACEBACK not in text
    assert run_folder.zip_problem(out / "model.zip") is None and not (out / "final_eval.json").exists()


# --------------------------------------------------------------------------- refusals


def test_an_existing_run_folder_is_refused_without_resume_or_overwrite(tmp_path):
    out = tmp_path / "run"
    (out / "monitor").mkdir(parents=True)
    (out / "config.yaml").write_text("name: old\n")
    (out / "monitor" / "env_0.monitor.csv").write_text("#{}\nr,l,t\n1,2,3\n")
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    r = _run(PPO_SCRIPT, "--config", _write(tmp_path / "c.yaml", _cfg()), "--out", out, "--no-progress")
    assert r.returncode == 1 and TRACEBACK not in r.stderr
    assert "--resume" in r.stderr and "--overwrite" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before


@pytest.mark.slow
def test_overwrite_clears_the_runs_own_files_and_keeps_the_users(tmp_path):
    out = tmp_path / "run"
    (out / "checkpoints").mkdir(parents=True)
    (out / "config.yaml").write_text("name: old\n")
    (out / "checkpoints" / "ppo_999999_steps.zip").write_bytes(b"an old run's checkpoint")
    (out / "notes.txt").write_text("mine")
    r = _run(PPO_SCRIPT, "--config", _write(tmp_path / "c.yaml", _cfg()), "--out", out, "--overwrite",
             "--no-progress")
    assert r.returncode == 0, r.stderr[-3000:]
    assert (out / "notes.txt").read_text() == "mine" and "kept notes.txt" in r.stdout
    assert run_folder.last_checkpoint(out)[2] == 256  # the old checkpoint went
    # a run initialised from the folder --overwrite would clear is refused before anything goes
    r = _run(PPO_SCRIPT, "--config", tmp_path / "c.yaml", "--out", out, "--overwrite", "--init-from", out,
             "--no-progress")
    assert r.returncode == 1 and "would clear" in r.stderr and TRACEBACK not in r.stderr
    assert (out / "model.zip").is_file()
    assert yaml.safe_load((out / "config.yaml").read_text())["name"] == "tiny"
    # a folder that holds no run is not cleared
    other = tmp_path / "not_a_run"
    other.mkdir()
    (other / "thesis.tex").write_text("precious")
    r = _run(PPO_SCRIPT, "--config", tmp_path / "c.yaml", "--out", other, "--overwrite", "--no-progress")
    assert r.returncode == 1 and "holds no run" in r.stderr and TRACEBACK not in r.stderr
    assert (other / "thesis.tex").read_text() == "precious"


def _fake_run(out: Path, cfg: dict) -> bytes:
    out.mkdir(parents=True)
    (out / "config.yaml").write_text(yaml.safe_dump(cfg))
    return (out / "config.yaml").read_bytes()


@pytest.mark.slow
def test_resume_with_another_config_is_refused_before_anything_is_written(tmp_path):
    out = tmp_path / "run"
    saved = _fake_run(out, _cfg())
    other = _write(tmp_path / "other.yaml", _cfg(ppo={**TINY["ppo"], "learning_rate": 1.0e-3}))
    r = _run(PPO_SCRIPT, "--resume", out, "--config", other, "--no-progress")
    assert r.returncode == 1 and TRACEBACK not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "ppo.learning_rate (run: unset, --config: 0.001)" in r.stderr and str(other) in r.stderr
    assert (out / "config.yaml").read_bytes() == saved and sorted(p.name for p in out.iterdir()) == ["config.yaml"]
    # the same config with another total is no mismatch; here it stops at the missing checkpoint, still writing nothing
    longer = _write(tmp_path / "longer.yaml", _cfg(total_timesteps=10_000))
    r = _run(PPO_SCRIPT, "--resume", out, "--config", longer, "--no-progress")
    assert r.returncode == 1 and "no checkpoint" in r.stderr and TRACEBACK not in r.stderr
    assert (out / "config.yaml").read_bytes() == saved and sorted(p.name for p in out.iterdir()) == ["config.yaml"]
    # a broken saved config is named as the file at fault
    (out / "config.yaml").write_text("name: [unclosed\n")
    r = _run(PPO_SCRIPT, "--resume", out, "--no-progress")
    assert r.returncode == 1 and f"{out / 'config.yaml'}: not valid YAML" in r.stderr and TRACEBACK not in r.stderr


@pytest.mark.slow  # 2-4 s: out of the fast tier
def test_resume_and_overwrite_or_a_missing_run_are_refused(tmp_path):
    r = _run(PPO_SCRIPT, "--resume", tmp_path / "nowhere", "--no-progress")
    assert r.returncode == 1 and "no such run folder" in r.stderr and not (tmp_path / "nowhere").exists()
    _fake_run(tmp_path / "run", _cfg())
    r = _run(PPO_SCRIPT, "--resume", tmp_path / "run", "--overwrite", "--no-progress")
    assert r.returncode == 1 and "exclude each other" in r.stderr
    r = _run(PPO_SCRIPT, "--no-progress")
    assert r.returncode == 1 and "--config" in r.stderr and TRACEBACK not in r.stderr


def _truncated_zip(path: Path) -> None:
    buf = path.with_suffix(".full")
    with zipfile.ZipFile(buf, "w") as z:
        z.writestr("data", json.dumps({"policy_class": "x"}))
        z.writestr("policy.pth", os.urandom(20_000))
    data = buf.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    buf.unlink()


@pytest.mark.slow
@pytest.mark.parametrize("which", ["model.zip", "best/best_model.zip"])
def test_evaluate_refuses_a_truncated_model_in_one_line(tmp_path, which):
    run = tmp_path / "run"
    _fake_run(run, _cfg())
    (run / "best").mkdir()
    if which != "model.zip":
        _truncated_zip(run / "model.zip")  # unread: the best model is evaluated
    _truncated_zip(run / which)
    r = _run(EVAL_SCRIPT, run, "--episodes", "1")
    assert r.returncode == 1 and TRACEBACK not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert f"{run / which}: incomplete model file" in r.stderr


def test_evaluate_a_run_stopped_before_its_end_says_how_to_finish_it(tmp_path):
    run = tmp_path / "run"
    _fake_run(run, _cfg())
    (run / "checkpoints").mkdir()
    (run / ".tmp_123_model.zip").write_bytes(b"PK\x03\x04 cut short")  # a kill during the save
    r = _run(EVAL_SCRIPT, run, "--episodes", "1")
    assert r.returncode == 1 and TRACEBACK not in r.stderr
    assert "no model.zip" in r.stderr and f"--resume {run}" in r.stderr


# --------------------------------------------------------------------------- bad configs

BAD = object()  # a marker: the case writes its own files


def _set(cfg: dict, dotted: str, value) -> dict:
    node = cfg
    *parents, last = dotted.split(".")
    for k in parents:
        node = node.setdefault(k, {})
    if value is None and last.startswith("-"):
        node.pop(last[1:], None)
    else:
        node[last] = value
    return cfg


CATALOG = [
    # (id, change: {dotted field: value} or the file's text, expected fragment of the one line)
    ("unknown field", {"n_env": 2}, "unknown field(s) ['n_env']; valid:"),
    ("n_envs text", {"n_envs": "two"}, "n_envs = 'two' must be an integer in [1, 1024]"),
    ("n_envs zero", {"n_envs": 0}, "n_envs = 0 must be an integer in [1, 1024]"),
    ("n_envs bool", {"n_envs": True}, "n_envs = True must be an integer in [1, 1024]"),
    ("seed float", {"seed": 1.5}, "seed = 1.5 must be an integer in [0, "),
    ("seed negative", {"seed": -1}, "seed = -1 must be an integer in [0, "),
    ("total_timesteps as 1e5", "total_timesteps: 1e5", "total_timesteps = '1e5' must be an integer in [1, 1000000000000] (YAML "
     "reads 1e5 as text; write 100000)"),
    ("total_timesteps negative", {"total_timesteps": -10}, "total_timesteps = -10 must be an integer in [1, 1000000000000]"),
    ("max_episode_steps zero", {"max_episode_steps": 0}, "max_episode_steps = 0 must be an integer in [1, 10000000]"),
    ("ppo unknown field", {"ppo.n_stepz": 64}, "ppo: unknown field(s) ['n_stepz']; valid: learning_rate, n_steps"),
    ("ppo n_steps zero", {"ppo.n_steps": 0}, "ppo.n_steps = 0 must be an integer >= 1"),
    ("ppo learning_rate as 3e-4", "ppo: {learning_rate: 3e-4}", "ppo.learning_rate = '3e-4' must be a number > 0 "
     "(YAML reads 3e-4 as text; write it with a decimal point, e.g. 0.0003)"),
    ("ppo learning_rate negative", {"ppo.learning_rate": -0.1}, "ppo.learning_rate = -0.1 must be a number > 0"),
    ("ppo gamma above one", {"ppo.gamma": 1.5}, "ppo.gamma = 1.5 must be a number in (0, 1]"),
    ("ppo gamma too large for a float", {"ppo.gamma": 10 ** 400}, "ppo.gamma = 100000000000000000...0000000000000000000 "
     "must be a number in (0, 1]"),
    ("env control_dt too large for a float", {"env.control_dt": 10 ** 400}, "env: control_dt=1000000"),
    ("total_timesteps too large", {"total_timesteps": 10 ** 400}, "total_timesteps = 100000000000000000...0000000000000000000 "
     "must be an integer in [1, 1000000000000]"),
    ("name with a NUL", {"name": "a\x00b"}, "must be a non-empty folder name of at most 200 bytes"),
    ("a number of 5000 digits", "name: tiny\nseed: " + "7" * 5000 + "\n", "holds a number YAML cannot read"),
    ("ppo batch_size one", {"ppo.batch_size": 1}, "ppo.batch_size = 1 must be an integer >= 2"),
    ("ppo one-step rollouts", {"n_envs": 1, "ppo.n_steps": 1}, "n_steps * n_envs must be >= 2"),
    ("ppo not a mapping", {"ppo": [1, 2]}, "ppo = [1, 2] must be a mapping of PPO arguments"),
    ("ppo net_arch negative", {"ppo.policy_kwargs.net_arch": [64, -1]},
     "ppo.policy_kwargs.net_arch = [64, -1] must be a list of layer sizes"),
    ("ppo policy_kwargs unknown", {"ppo.policy_kwargs.activation": "tanh"},
     "ppo.policy_kwargs: unknown field(s) ['activation']; valid: net_arch"),
    ("eval freq zero", {"eval.freq_steps": 0}, "eval.freq_steps = 0 must be an integer >= 1"),
    ("eval not a mapping", {"eval": 5}, "eval = 5 must be a mapping of evaluation settings: freq_steps, episodes"),
    ("eval unknown field", {"eval.every": 100}, "eval: unknown field(s) ['every']; valid: freq_steps, episodes"),
    ("checkpoint freq text", {"checkpoint.freq_steps": "often"}, "checkpoint.freq_steps = 'often' must be an "
     "integer >= 1"),
    ("normalize bool text", {"normalize.norm_obs": "yes"}, "normalize.norm_obs = 'yes' must be true or false"),
    ("normalize clip negative", {"normalize.clip_obs": -1.0}, "normalize.clip_obs = -1.0 must be a number > 0"),
    ("env refuses an action mode", {"env.action_mode": "fly"}, "env.action_mode='fly'; valid:"),
    ("env model missing", {"env.model": "amputee_gym/models/no_such_walker.yaml"},
     "env.model 'amputee_gym/models/no_such_walker.yaml': no such file"),
    ("env unknown argument", {"env.foo": 1}, "env: unknown argument(s) ['foo'] of AmputeeWalk-v1; valid: model,"),
    ("env not a mapping", {"env": "amputee_walker"}, "env = 'amputee_walker' must be a mapping of AmputeeWalkEnv"),
    ("eval_env refused", {"eval_env": {"slope_deg": "steep"}}, "eval_env.slope_deg='steep' must be a number of degrees"),
    ("eval_env not a mapping", {"eval_env": [1, 2]}, "eval_env is a mapping of env arguments"),
    ("n_envs unbounded", {"n_envs": 100000}, "n_envs = 100000 must be an integer in [1, 1024]"),
    ("heel-strike decisions on the trunk walker", {"env": {"id": "AmputeeWalkTrunk-v1"}, "decision": "heel_strike"},
     "AmputeeWalkTrunk-v1 takes decision: control"),
    ("name with a slash", {"name": "../escape"}, "name = '../escape' must be a non-empty folder name"),
    ("no ppo field", {"-ppo": None}, "needs a 'ppo' field"),
    ("decision unknown", {"decision": "sometimes"}, "decision = 'sometimes'; valid: control"),
    ("yaml syntax error", "name: tiny\nenv: {model: amputee_walker\nppo: {}\n", "not valid YAML: line 3, column 4:"),
    ("a list, not a mapping", "- name: tiny\n- ppo: {}\n", "a training config is a mapping of fields"),
    ("an empty file", "", "this file holds nothing"),
    ("missing file", None, "no such config file"),
    ("missing base", "base: no_such_base.yaml\n", "base = 'no_such_base.yaml': no such config file"),
    ("base cycle", "base: cfg.yaml\n", "makes a cycle"),
    ("base not a path", "base: 5\n", "base = 5 must be the path of another config file"),
]


def _catalog_config(tmp_path: Path, change) -> Path:
    path = tmp_path / "cfg.yaml"
    if change is None:
        return path  # not there
    if isinstance(change, str):
        if change.startswith(("total_timesteps", "ppo:")):  # a field over TINY, as text
            base = _write(tmp_path / "tiny.yaml", _cfg())
            path.write_text(f"base: {base.name}\n{change}\n")
        else:
            path.write_text(change)
        return path
    cfg = _cfg()
    for dotted, value in change.items():
        _set(cfg, dotted, value)
    return _write(path, cfg)


@pytest.mark.slow  # a trainer subprocess per entry
@pytest.mark.parametrize("change,fragment", [c[1:] for c in CATALOG], ids=[c[0] for c in CATALOG])
def test_a_bad_training_config_is_one_line_before_any_run_folder(tmp_path, change, fragment):
    cfg_path = _catalog_config(tmp_path, change)
    out = tmp_path / "runs" / "run"
    r = _run(PPO_SCRIPT, "--config", cfg_path, "--out", out, "--no-progress", timeout=120)
    assert r.returncode == 1, (r.returncode, r.stdout[-500:], r.stderr[-2000:])
    assert TRACEBACK not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith(f"{cfg_path}") and fragment in lines[0], lines[0]
    assert not (tmp_path / "runs").exists()


def test_the_catalog_has_every_kind_of_mistake():
    assert len(CATALOG) >= 15 and len({c[0] for c in CATALOG}) == len(CATALOG)


# --------------------------------------------------------------------------- pieces


def test_base_configs_merge_key_by_key_and_the_run_saves_the_resolved_config(tmp_path):
    _write(tmp_path / "base.yaml", _cfg(eval={"freq_steps": 512, "episodes": 3}))
    (tmp_path / "sub").mkdir()
    child = tmp_path / "sub" / "child.yaml"
    child.write_text("base: ../base.yaml\nname: child\nenv: {slope_deg: 1.0}\nppo: {n_epochs: 3}\n"
                     "eval: {episodes: 1}\n")
    cfg = ppo.load_config(child)
    assert cfg["name"] == "child" and "base" not in cfg
    assert cfg["env"] == {**TINY["env"], "slope_deg": 1.0}
    assert cfg["ppo"] == {**TINY["ppo"], "n_epochs": 3}
    assert cfg["eval"] == {"freq_steps": 512, "episodes": 1}
    assert cfg["checkpoint"] == TINY["checkpoint"] and cfg["seed"] == 3
    # a base that names the child back: a cycle, named
    (tmp_path / "base.yaml").write_text("base: sub/child.yaml\n")
    with pytest.raises(SystemExit, match="makes a cycle"):
        ppo.load_config(child)


def test_atomic_file_keeps_the_old_file_when_a_save_is_cut_short(tmp_path):
    target = tmp_path / "model.zip"
    target.write_bytes(b"old")

    def cut_short(p: Path) -> None:
        p.write_bytes(b"half a new fi")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_folder.atomic_file(target, cut_short)
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"]
    run_folder.atomic_file(target, lambda p: p.write_bytes(b"new"))
    assert target.read_bytes() == b"new" and sorted(p.name for p in tmp_path.iterdir()) == ["model.zip"]


@pytest.mark.slow
def test_a_checkpoint_whose_evaluation_was_cut_off_is_evaluated_on_resume(tmp_path):
    """The checkpoint is written before its evaluation; a process killed in between leaves
    a checkpoint on the evaluation grid with no evaluation in the history. The resumed
    process evaluates it before it trains on, so every grid point is evaluated once."""
    cfg_path = _write(tmp_path / "cut.yaml", _cfg())
    out = tmp_path / "run"
    done = _run(PPO_SCRIPT, "--config", cfg_path, "--out", out, "--no-progress")
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    h = _history(out)
    assert h["timesteps"] == [256] and run_folder.last_checkpoint(out)[2] == 256
    # as after a SIGKILL during the evaluation at 256 timesteps
    run_folder.save_history(out / "eval" / "evaluations.npz", {k: [] for k in h})
    more = _run(PPO_SCRIPT, "--resume", out, "--total-timesteps", 512, "--no-progress")
    assert more.returncode == 0, more.stdout[-3000:] + more.stderr[-3000:]
    after = _history(out)
    assert after["timesteps"] == [256, 512]
    assert [len(r) for r in after["results"]] == [2, 2]
    assert "evaluation at 256 timesteps" in more.stdout


def test_rewind_moves_what_follows_the_checkpoint_aside(tmp_path):
    out = tmp_path / "run"
    (out / "monitor").mkdir(parents=True)
    run_folder.save_history(out / "eval" / "evaluations.npz", {
        "timesteps": [256, 512, 768, 1024], "results": [[1.0, 2.0], [5.0, 6.0], [9.0, 9.5], [3.0, 3.0]],
        "ep_lengths": [[10, 10], [20, 20], [30, 30], [40, 40]]})
    (out / "best").mkdir()
    (out / "best" / "best_model.zip").write_bytes(b"x")
    head = '#{"t_start": 100.0, "env_id": "None"}\nr,l,t,distance_m,run_steps\n'
    # env steps at the checkpoint of 512 timesteps (2 envs): 256; the last row is cut short
    (out / "monitor" / "env_0.monitor.csv").write_text(head + "1.0,100,1.0,0.5,100\n2.0,150,2.0,0.7,250\n"
                                                       "3.0,50,3.0,0.2,300\n4.0,20,3.5,0.1,32")
    assert run_folder.rewind_history(out, 512, 2) == (2, 1)
    h = run_folder.load_history(out / "eval" / "evaluations.npz")
    assert h["timesteps"] == [256, 512] and h["results"] == [[1.0, 2.0], [5.0, 6.0]]
    assert run_folder.load_history(out / "eval" / "superseded.npz")["timesteps"] == [768, 1024]
    log = (out / "monitor" / "env_0.monitor.csv").read_text()
    assert log == head + "1.0,100,1.0,0.5,100\n2.0,150,2.0,0.7,250\n"
    assert (out / "monitor" / "env_0.superseded.csv").read_text() == head + "3.0,50,3.0,0.2,300\n"
    # the bar for a new best model counts the superseded evaluations (mean 9.25 at 768)
    assert run_folder.best_so_far(out) == 9.25
    # a monitor log from before run_steps was logged is kept aside whole
    (out / "monitor" / "env_1.monitor.csv").write_text('#{"t_start": 1.0}\nr,l,t\n1,2,3\n')
    run_folder.rewind_history(out, 512, 2)
    assert (out / "monitor" / "env_1.earlier.monitor.csv").exists()
    assert not (out / "monitor" / "env_1.monitor.csv").exists()


def _good_env():
    import gymnasium as gym

    return gym.wrappers.TimeLimit(gym.make("Pendulum-v1").unwrapped, max_episode_steps=5)


def _bad_env():
    raise ValueError("slope_deg='steep' must be a number of degrees")


@pytest.mark.slow
def test_grouped_vec_env_raises_a_worker_s_env_error_and_closes_past_dead_workers():
    from amputee_gym.env.grouped_vec_env import GroupedSubprocVecEnv

    with pytest.raises(ValueError, match="slope_deg='steep'"):
        GroupedSubprocVecEnv([_good_env, _bad_env], envs_per_worker=1)
    venv = GroupedSubprocVecEnv([_good_env, _good_env], envs_per_worker=1)
    venv.reset()
    os.kill(venv.processes[1].pid, signal.SIGKILL)
    venv.processes[1].join(timeout=10)
    with pytest.raises(EOFError, match="worker 1"):
        venv.step(np.zeros((2, 1), dtype=np.float32))
    venv.close()  # no BrokenPipeError
    assert venv.closed and not any(p.is_alive() for p in venv.processes)


COMMITTED_CONFIGS = sorted([*(ROOT / "configs" / "train").glob("*.yaml"), *(ROOT / "experiments" / "configs").rglob("*.yaml")])


@pytest.mark.slow
@pytest.mark.parametrize("path", COMMITTED_CONFIGS, ids=[str(p.relative_to(ROOT)) for p in COMMITTED_CONFIGS])
def test_every_committed_config_builds_its_env(path):
    """Each committed training config passes the schema (its ``base:`` chain merged) and
    its training and evaluation envs build and take one step."""
    from amputee_gym.training.run_config import eval_env_kwargs, load_config

    cfg = load_config(path)
    for kwargs in (cfg["env"], eval_env_kwargs(cfg)):
        env = ppo.make_env(kwargs, cfg["max_episode_steps"])
        env.reset(seed=0)
        env.step(env.action_space.sample() * 0)
        env.close()


def test_an_output_may_not_be_a_runs_own_file(tmp_path):
    """``--json`` or ``--rerun`` at a run's ``model.zip``, ``config.yaml`` or a file in
    its folders is refused before any work; a file beside the run's is written."""
    from amputee_gym.model.model import ModelError
    from amputee_gym.outputs import check_output_file

    run = tmp_path / "run"
    (run / "best").mkdir(parents=True)
    (run / "config.yaml").write_text("name: x\n")
    (run / "model.zip").write_bytes(b"weights")
    for name in ("model.zip", "config.yaml", "best/best_model.zip", "vecnormalize.json", "vecnormalize.pkl"):
        with pytest.raises(ModelError, match="is a file of the training run"):
            check_output_file(str(run / name), "--json")
    check_output_file(str(run / "my_eval.json"), "--json")  # the user's own name: allowed
    check_output_file(str(tmp_path / "model.zip"), "--json")  # no run there
    for flag in ("--json", "--rerun"):
        r = _run(EVAL_SCRIPT, str(run), flag, str(run / "model.zip"))
        assert r.returncode != 0 and "is a file of the training run" in r.stderr and TRACEBACK not in r.stderr
        assert (run / "model.zip").read_bytes() == b"weights"


class _Planted:
    """A pickle that, when loaded, writes ``marker``: what a hostile policy folder holds."""

    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self):
        return exec, (f"open({str(self.marker)!r}, 'w').write('ran')",)


def _hostile_folder(folder: Path, marker: Path) -> None:
    """The shipped hip_level policy, its model.zip's observation space replaced by a planted
    pickle and a planted vecnormalize.pkl beside its JSON statistics."""
    import base64
    import pickle
    import shutil

    from amputee_gym.policies import shipped_path

    shutil.copytree(shipped_path("hip_level"), folder)
    payload = base64.b64encode(pickle.dumps(_Planted(marker))).decode()
    with zipfile.ZipFile(shipped_path("hip_level") / "model.zip") as z:
        members = {n: z.read(n) for n in z.namelist()}
    data = json.loads(members["data"])
    data["observation_space"][":serialized:"] = payload
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(folder / "model.zip", "w") as z:
        for n, b in members.items():
            z.writestr(n, b)
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(_Planted(marker)))


@pytest.mark.slow
def test_no_command_runs_code_planted_in_a_policy_folder(tmp_path):
    """A folder whose model.zip and vecnormalize.pkl would write a marker when unpickled:
    evaluate, policies.load, select_model and --init-from use it, and the marker never
    appears; a folder with only the pickle is refused, naming the converter. The payload is
    live: stable-baselines3's own PPO.load writes the marker."""
    marker = tmp_path / "marker"
    folder = tmp_path / "shared_policy"
    _hostile_folder(folder, marker)
    r = _run(EVAL_SCRIPT, folder, "--episodes", "1", "--seconds", "1")
    assert r.returncode == 0, r.stderr[-2000:]
    from amputee_gym import policies

    pol = policies.load(folder)
    env = pol.make_env()
    obs, _ = env.reset(seed=0)
    assert env.action_space.contains(pol(obs, env))
    r = _run(ROOT / "train" / "select_model.py", folder, "--episodes", "1")
    assert r.returncode == 0, r.stderr[-2000:]
    cfg = yaml.safe_load((folder / "config.yaml").read_text())
    cfg.update(total_timesteps=256, n_envs=1, ppo={**cfg["ppo"], "n_steps": 256, "batch_size": 64, "n_epochs": 1},
               eval={"freq_steps": 10_000, "episodes": 1}, checkpoint={"freq_steps": 10_000})
    out = tmp_path / "tuned"
    r = _run(PPO_SCRIPT, "--config", _write(tmp_path / "c.yaml", cfg), "--out", out, "--init-from", folder,
             "--no-progress", "--no-tensorboard")
    assert r.returncode == 0, r.stderr[-2000:]
    assert not marker.exists()
    (folder / "vecnormalize.json").unlink()
    r = _run(EVAL_SCRIPT, folder, "--episodes", "1", "--seconds", "1")
    assert r.returncode == 1 and "vecnormalize.pkl beside it is a pickle" in r.stderr and "policy_files" in r.stderr
    assert TRACEBACK not in r.stderr and not marker.exists()
    r = subprocess.run([sys.executable, "-c", "from stable_baselines3 import PPO; import sys; "
                        "PPO.load(sys.argv[1], device='cpu')", str(folder / "model.zip")], capture_output=True)
    assert marker.read_text() == "ran"


def test_converting_an_older_run_refuses_a_folder_others_may_write(tmp_path):
    """policy_files.convert_run unpickles, as the user asks, only a folder of their own."""
    import pickle

    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    from amputee_gym.training.policy_files import convert_run, read_statistics

    run = tmp_path / "old_run"
    run.mkdir()
    import gymnasium as gym

    vn = VecNormalize(DummyVecEnv([lambda: gym.make("Pendulum-v1")]))
    vn.obs_rms.mean[:] = [0.1, 0.2, 0.3]
    with open(run / "vecnormalize.pkl", "wb") as f:
        pickle.dump(vn, f)
    run.chmod(0o777)
    with pytest.raises(SystemExit, match="its folder is writable by others"):
        convert_run(run)
    run.chmod(0o755)
    assert convert_run(run) == [run / "vecnormalize.json"]
    assert read_statistics(run / "vecnormalize.json").obs_mean.tolist() == [0.1, 0.2, 0.3]


@pytest.mark.slow
def test_a_resume_without_its_statistics_or_below_its_own_steps_is_refused(tmp_path):
    """Before anything is built or written: a checkpoint whose normalisation statistics
    are missing (new ones would not be the policy's), and a total below what the run
    has already trained."""
    out = tmp_path / "run"
    saved = _fake_run(out, _cfg())
    (out / "checkpoints").mkdir()
    with zipfile.ZipFile(out / "checkpoints" / "ppo_512_steps.zip", "w") as z:
        z.writestr("data", "{}")
    r = _run(PPO_SCRIPT, "--resume", out, "--no-progress")
    assert r.returncode == 1 and "no normalisation statistics" in r.stderr and TRACEBACK not in r.stderr
    (out / "checkpoints" / "ppo_vecnormalize_512_steps.json").write_bytes(b"x")
    r = _run(PPO_SCRIPT, "--resume", out, "--total-timesteps", "256", "--no-progress")
    assert r.returncode == 1 and "below the 512 timesteps" in r.stderr and TRACEBACK not in r.stderr
    assert (out / "config.yaml").read_bytes() == saved


@pytest.mark.parametrize("argv, fragment", [
    (["scripted", "--seconds", "1e300"], "--seconds 1e+300: give a horizon in [0.02, 3600] s"),
    (["scripted", "--seconds", "0.001"], "--seconds 0.001: give a horizon in [0.02, 3600] s"),
    (["scripted", "--episodes", "100000000000"], "give a number of episodes in [1, 10000]"),
    (["scripted", "--episodes", "0"], "give a number of episodes in [1, 10000]"),
])
def test_an_evaluations_size_is_bounded_before_any_episode(argv, fragment):
    from amputee_gym.training.evaluate import main

    with pytest.raises(SystemExit, match=re.escape(fragment)):
        main(argv)


def test_a_source_walker_baseline_with_a_trunk_config_is_one_line():
    from amputee_gym.training.evaluate import main

    with pytest.raises(SystemExit, match="its env is AmputeeWalkTrunk-v1, and the baseline 'passive' walks"):
        main(["passive", "--config", str(ROOT / "configs" / "train" / "trunk_damping.yaml"), "--episodes", "1"])


@pytest.mark.slow
def test_init_from_another_envs_policy_or_cut_statistics_is_refused_before_any_folder(tmp_path):
    src = tmp_path / "trunk_run"
    src.mkdir()
    (src / "config.yaml").write_text(yaml.safe_dump({**_cfg(), "env": {"id": "AmputeeWalkTrunk-v1"}}))
    with zipfile.ZipFile(src / "model.zip", "w") as z:
        z.writestr("data", "{}")
    (src / "vecnormalize.json").write_bytes(b'{"format": "amputee_gym VecNorm')
    out = tmp_path / "new"
    r = _run(PPO_SCRIPT, "--config", _write(tmp_path / "c.yaml", _cfg()), "--out", out, "--init-from", src,
             "--no-progress")
    assert r.returncode == 1 and "trained on AmputeeWalkTrunk-v1, this config trains AmputeeWalk-v1" in r.stderr
    assert TRACEBACK not in r.stderr and not out.exists()
    (src / "config.yaml").write_text(yaml.safe_dump(_cfg()))
    r = _run(PPO_SCRIPT, "--config", tmp_path / "c.yaml", "--out", out, "--init-from", src, "--no-progress")
    assert r.returncode == 1 and "not VecNormalize statistics (not JSON" in r.stderr
    assert TRACEBACK not in r.stderr and not out.exists()


def test_select_model_names_a_checkpoint_cut_short(tmp_path):
    run = tmp_path / "run"
    _fake_run(run, _cfg())
    with zipfile.ZipFile(run / "model.zip", "w") as z:
        z.writestr("policy.pth", b"weights")
    (run / "vecnormalize.json").write_bytes(b"x")
    (run / "checkpoints").mkdir()
    (run / "checkpoints" / "ppo_512_steps.zip").write_bytes(b"PK\x03\x04 cut short")
    (run / "checkpoints" / "ppo_vecnormalize_512_steps.json").write_bytes(b"x")
    r = _run(ROOT / "train" / "select_model.py", run, "--episodes", "1")
    assert r.returncode == 1 and "ppo_512_steps.zip: not a complete model file" in r.stderr
    assert TRACEBACK not in r.stderr


@pytest.mark.slow
def test_a_finished_run_without_its_final_evaluation_resumes_into_it(tmp_path):
    """A run trains whole rollouts, so it ends up to one rollout past its total; resumed at
    that total (as a sweep resumes a trial whose final evaluation failed), it trains no more
    and writes its final evaluation."""
    out = tmp_path / "run"
    cfg = _cfg(total_timesteps=300)  # 2 rollouts of 256: it trains 512
    r = _run(PPO_SCRIPT, "--config", _write(tmp_path / "c.yaml", cfg), "--out", out, "--no-progress",
             "--no-tensorboard")
    assert r.returncode == 0, r.stderr[-2000:]

    def weights() -> bytes:
        with zipfile.ZipFile(out / "model.zip") as z:
            return z.read("policy.pth")

    before = weights()
    (out / "final_eval.json").unlink()
    r = _run(PPO_SCRIPT, "--resume", out, "--no-progress", "--no-tensorboard")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "nothing to train" in r.stdout and (out / "final_eval.json").is_file()
    assert weights() == before  # no step trained
