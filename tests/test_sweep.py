"""Sweeps on Ray Tune (train/sweep.py) and their aggregation with rliable (train/aggregate.py).

The fast tests check the ``--set`` grammar, the schema's keys and values, and the
aggregation's IQM against its definition. The slow ones run real sweeps of tiny
trainings on a local Ray, kill one and restart it, and join a cluster started with
``ray start --head``; every Ray process they start is checked to listen on loopback
only, and stopped by its process id at the end (never ``ray stop``, which stops every
Ray on the machine).
"""

import hashlib
import ipaddress
import json
import math
import re
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SWEEP = ROOT / "train" / "sweep.py"
EVALUATE = ROOT / "train" / "evaluate.py"

from amputee_gym.training import sweep as sw

TINY = {
    "name": "tiny", "env": {"model": "amputee_walker", "action_mode": "hip", "slope_deg": 2.25},
    "max_episode_steps": 100, "n_envs": 1, "seed": 3, "total_timesteps": 2048,
    "normalize": {"norm_obs": True, "norm_reward": True},
    "ppo": {"n_steps": 256, "batch_size": 128, "n_epochs": 2, "policy_kwargs": {"net_arch": [32, 32]}},
    "eval": {"freq_steps": 512, "episodes": 2}, "checkpoint": {"freq_steps": 512},
}
#: what train/ppo.py leaves in a finished run folder
RUN_FILES = ("model.zip", "vecnormalize.json", "learning_curve.png", "final_eval.json", "best_rollout.rrd",
             "eval/evaluations.npz", "config.yaml", "best/best_model.zip", "best/vecnormalize.json")


def _config(tmp_path, **over) -> Path:
    cfg = json.loads(json.dumps(TINY))
    cfg.update(over)
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump(cfg))
    return p


# --------------------------------------------------------------------------- the --set grammar (fast)

def test_set_values_split_outside_brackets_and_read_exponents_as_numbers():
    assert sw.parse_set("ppo.learning_rate=1e-4,3e-4") == ("ppo.learning_rate", {"values": [1e-4, 3e-4]})
    assert sw.parse_set("total_timesteps=1e5,2e5") == ("total_timesteps", {"values": [100_000, 200_000]})
    assert isinstance(sw.parse_set("total_timesteps=1e5")[1]["values"][0], int)
    assert sw.parse_set("ppo.policy_kwargs.net_arch=[64,64],[128, 128]")[1] == {"values": [[64, 64], [128, 128]]}
    assert sw.parse_set("env.action_mode=hip,hip+damping")[1] == {"values": ["hip", "hip+damping"]}
    assert sw.parse_set("ppo.target_kl=null,0.02")[1] == {"values": [None, 0.02]}
    assert sw.parse_set("ppo.learning_rate=1.0e-5..1.0e-3:log")[1] == {"range": [1e-5, 1e-3], "log": True,
                                                                       "integer": False}
    assert sw.parse_set("ppo.n_epochs=2..10")[1] == {"range": [2, 10], "log": False, "integer": True}


@pytest.mark.parametrize("item, fragment", [
    ("ppo.learning_rate", "KEY=V1,V2"),
    ("ppo.learning_rate=", "KEY=V1,V2"),
    ("ppo.learning_rate=1e-4,,3e-4", "empty value"),
    ("ppo.learning_rate=1e-4,1e-4", "given twice"),
    ("ppo.learning_rate=3..1", "LO < HI"),
    ("ppo.learning_rate=0..1:log", "LO > 0"),
])
def test_a_malformed_set_says_what_to_write(item, fragment):
    with pytest.raises(SystemExit, match=fragment):
        sw.parse_set(item)


@pytest.mark.parametrize("key, fragment", [
    ("ppo.lr", "ppo.learning_rate"),                   # the valid fields are listed
    ("ppo.policy_kwargs.arch", "net_arch"),
    ("env.slop_deg", "slope_deg"),
    ("env.reward_weights.forward.x", "reward_weights"),
    ("seed", "--seeds"),
    ("name", "--out"),
    ("n_envs.x", "single value"),
    ("learning_rate", "ppo.FIELD"),
])
def test_a_key_outside_the_config_schema_is_refused_with_what_is_valid(key, fragment):
    with pytest.raises(SystemExit, match=fragment):
        sw.check_key(key)


@pytest.mark.parametrize("key", ["ppo.learning_rate", "ppo.policy_kwargs.net_arch", "env.slope_deg",
                                 "env.reward_weights.forward", "eval_env.slope_deg", "normalize.gamma", "n_envs",
                                 "eval.episodes", "checkpoint.freq_steps", "total_timesteps"])
def test_keys_of_the_schema_are_accepted(key):
    sw.check_key(key)


@pytest.mark.parametrize("change, fragment", [
    (["--set", "ppo.learning_rate=3e-4,-1"], "ppo.learning_rate = -1"),
    (["--set", "n_envs=2,0"], "n_envs = 0"),
    (["--set", "env.slope_deg=2.0,abc"], "slope_deg"),
    (["--set", "ppo.learning_rate=1e-4..1e-3"], "for --search optuna"),
    (["--search", "optuna", "--trials", "2", "--set", "ppo.policy_kwargs.net_arch=[8],[16]"], "goes in a grid"),
    (["--search", "optuna", "--set", "ppo.learning_rate=1e-4..1e-3"], "--trials"),
    (["--search", "optuna", "--trials", "2", "--seeds", "3", "--set", "ppo.n_epochs=2..4"], "one seed per trial"),
    (["--trials", "3"], "--search optuna"),
    (["--seeds", "0"], r"give a number of seeds in \[1, 10000\]"),
    (["--address", "127.0.0.1:6379", "--num-cpus", "2"], "size a local Ray"),
])
def test_a_bad_sweep_is_refused_before_its_folder_or_ray(tmp_path, change, fragment):
    out = tmp_path / "sweep"
    with pytest.raises(SystemExit, match=fragment):
        sw.main(["--config", str(_config(tmp_path)), "--out", str(out), *change])
    assert not out.exists()


def test_trial_cpus_count_the_vector_env_s_worker_processes():
    assert sw.trial_cpus({"n_envs": 1}) == 1            # DummyVecEnv: the trainer steps it
    assert sw.trial_cpus({"n_envs": 2}) == 2            # SubprocVecEnv: a process per env
    assert sw.trial_cpus({"n_envs": 8, "envs_per_worker": 4}) == 2
    assert sw.trial_cpus({"n_envs": 9, "envs_per_worker": 4}) == 3
    # BatchedVecEnv: its C threads, no more than it has envs to run on them
    assert sw.trial_cpus({"n_envs": 8, "batch_threads": 2}) == 2
    assert sw.trial_cpus({"n_envs": 2, "batch_threads": 8}) == 2


def test_a_folder_of_another_sweep_is_refused(tmp_path):
    cfg = _config(tmp_path)
    out = tmp_path / "sweep"
    args = sw.argparse.Namespace(config=str(cfg), seeds=2, search=None, trials=None, metric="distance_m_mean")
    c = sw.load_config(cfg)
    sw.prepare_folder(out, sw.sweep_definition(args, c, [("ppo.n_epochs", {"values": [2, 3]})]), c)
    assert sorted(p.name for p in (out / "configs").iterdir()) == [f"p{i}_seed{s}.yaml" for i in (0, 1)
                                                                   for s in (3, 4)]
    assert yaml.safe_load((out / "configs" / "p1_seed4.yaml").read_text())["ppo"]["n_epochs"] == 3
    args.seeds = 3
    with pytest.raises(SystemExit, match="holds another sweep .* seeds"):
        sw.prepare_folder(out, sw.sweep_definition(args, c, [("ppo.n_epochs", {"values": [2, 3]})]), c)


def test_claimed_cpus_are_not_claimed_twice(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    cpus = sorted(os.sched_getaffinity(0))
    first, held = sw.claim_cpus(1)
    assert first == cpus[:1]
    if len(cpus) > 1:
        second, held2 = sw.claim_cpus(1)  # another trial: the next CPU
        assert second == cpus[1:2]
        for f in held2:
            f.close()
    assert sw.claim_cpus(len(cpus)) == ([], [])  # not as many free: no claim at all
    for f in held:
        f.close()
    again, held = sw.claim_cpus(len(cpus))  # released with the files
    assert again == cpus
    for f in held:
        f.close()


@pytest.mark.slow  # three interpreters start: over a second on a loaded machine
def test_the_launcher_runs_its_command_on_the_cpus_given_and_ends_it_with_its_parent():
    import psutil
    import textwrap

    cpu = min(os.sched_getaffinity(0))
    # the launcher's arguments: its parent's pid, the CPUs, then what ``python`` runs
    r = subprocess.run([sys.executable, "-c", sw._LAUNCH, str(os.getpid()), str(cpu), "-c",
                        "import os; print(sorted(os.sched_getaffinity(0)))"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"[{cpu}]", r.stderr
    parent = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import os, subprocess, sys, time
        p = subprocess.Popen([sys.executable, "-c", {sw._LAUNCH!r}, str(os.getpid()), "", "-c",
                              "import time; time.sleep(120)"])
        print(p.pid, flush=True)
        time.sleep(120)
        """)], stdout=subprocess.PIPE, text=True)
    child = psutil.Process(int(parent.stdout.readline()))
    parent.kill()  # as Ray kills a trial's worker
    parent.wait(timeout=30)
    child.wait(timeout=30)  # gone with its parent (psutil.TimeoutExpired otherwise)


def test_tune_state_that_others_can_write_is_not_restored(tmp_path):
    tune_dir = tmp_path / "tune"
    (tune_dir / "p0_seed0").mkdir(parents=True)
    pkl = tune_dir / "p0_seed0" / "params.pkl"
    pkl.write_bytes(b"")
    pkl.chmod(0o644)
    sw.check_private(tune_dir)  # this user's own: restored
    pkl.chmod(0o664)
    with pytest.raises(SystemExit, match="params.pkl: writable by others.*runs code"):
        sw.check_private(tune_dir)
    pkl.chmod(0o644)
    (tune_dir / "link").symlink_to(pkl)
    with pytest.raises(SystemExit, match="link: a link"):
        sw.check_private(tune_dir)


def test_loopback_addresses_are_told_from_others():
    assert sw.is_loopback(sw.address_host("127.0.0.1:6379"))
    assert sw.is_loopback(sw.address_host("localhost:6379"))
    assert sw.is_loopback(sw.address_host("[::1]:6379"))
    assert not sw.is_loopback(sw.address_host("10.0.0.5:6379"))
    assert not sw.is_loopback(sw.address_host("head.cluster:6379"))


@pytest.mark.slow  # importing rliable (arch, statsmodels, pandas, seaborn) takes about 2 s
def test_iqm_and_interval_follow_the_definition():
    from amputee_gym.training.aggregate import interval_estimates

    # IQM: the mean of the middle 50 % of the runs (Agarwal et al. 2021): 8 runs drop 2 at each end
    runs = [0.9, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 1.0]
    iqm, lo, hi, n = interval_estimates({"g": runs}, reps=1000)["g"]
    assert iqm == pytest.approx(np.mean([0.2, 0.3, 0.4, 0.5]))
    assert n == 8 and 0.0 <= lo < iqm < hi <= 1.0
    # a NaN run (no distance walked, no CoT) is left out; identical runs have a point interval
    iqm, lo, hi, n = interval_estimates({"g": [0.5, float("nan"), 0.5]}, reps=200)["g"]
    assert (iqm, lo, hi, n) == (0.5, 0.5, 0.5, 2)


def test_a_sweep_on_a_battery_gives_each_seed_s_pooled_falls_and_their_iqm(tmp_path, monkeypatch):
    """The battery's aggregation over a sweep's seeds: each trial's falls pooled over its
    conditions, then per grid point the IQM of the runs' fall rates (the mean of the
    middle 50 %: 4 runs keep the middle two), with a finished trial's rows reused from
    the cache key's model and battery, and an unfinished trial named."""
    from amputee_gym.training import aggregate

    from amputee_gym.battery import Battery, wilson_interval

    sweep = tmp_path / "sw"
    trials = [{"name": f"p0_seed{k}", "point": 0, "seed": k, "set": {}, "cpus": 1} for k in range(5)]
    (sweep).mkdir()
    (sweep / "sweep.json").write_text(json.dumps({"base": {"name": "x"}, "trials": trials, "mode": "grid",
                                                  "points": [{"index": 0, "set": {}, "label": "base config"}]}))
    for t in trials[:4]:
        (sweep / t["name"]).mkdir()
        (sweep / t["name"] / "model.zip").write_bytes(b"x")
    falls = {"p0_seed0": (1, 3), "p0_seed1": (5, 5), "p0_seed2": (9, 1), "p0_seed3": (10, 10)}  # a, b of 10 each
    battery = Battery("b", "", 10, 2.0, 100, {}, {"a": {}, "b": {}})

    def rows(sweep_, name, battery_, model, episodes, progress=None):
        return {c: {"episodes": 10, "falls": f, "fall_rate": f / 10} for c, f in zip("ab", falls[name])}

    monkeypatch.setattr(aggregate, "battery_trial", rows)
    out = aggregate.battery_sweep(sweep, battery, model="last", reps=500)
    assert out["unfinished"] == ["p0_seed4"]
    assert out["trials"]["p0_seed2"]["all"]["falls"] == 10
    assert out["trials"]["p0_seed2"]["all"]["fall_rate_wilson95"] == list(wilson_interval(10, 20))
    g = out["groups"]["x"]
    assert g["runs"] == 4
    assert g["all"]["iqm"] == pytest.approx(np.mean([0.5, 0.5]))       # pooled 0.2, 0.5, 0.5, 1.0
    assert g["a"]["iqm"] == pytest.approx(np.mean([0.5, 0.9]))         # 0.1, 0.5, 0.9, 1.0
    assert g["b"]["iqm"] == pytest.approx(np.mean([0.3, 0.5]))         # 0.3, 0.5, 0.1, 1.0
    assert json.loads((sweep / "battery-b.json").read_text())["groups"]["x"]["runs"] == 4


# --------------------------------------------------------------------------- Ray (slow)

def _loopback(ip: str) -> bool:
    a = ipaddress.ip_address(ip.split("%")[0])
    mapped = getattr(a, "ipv4_mapped", None)
    return (mapped or a).is_loopback


def _tree(procs):
    """The processes and all their descendants, as far as they still exist."""
    import psutil

    out = {}
    for p in procs:
        try:
            out[p.pid] = p
            for c in p.children(recursive=True):
                out[c.pid] = c
        except psutil.NoSuchProcess:
            pass
    return list(out.values())


def _ray_session(temp_dir: str):
    """The processes of the Ray whose temporary folder is ``temp_dir`` (those whose
    command line names it) with their descendants."""
    import psutil

    found = []
    for p in psutil.process_iter(["cmdline"]):
        try:
            if any(temp_dir in a for a in (p.info["cmdline"] or [])):
                found.append(p)
        except psutil.Error:
            pass
    return _tree(found)


def _cmdline(p) -> str:
    """A process's command line, or "" once it has exited (a zombie has none to read)."""
    import psutil

    try:
        return " ".join(p.cmdline())
    except psutil.Error:
        return ""


def _name(p) -> str:
    """A process's name, or "" once it is gone."""
    import psutil

    try:
        return p.name()
    except psutil.Error:
        return ""


def _listening(procs) -> set:
    import psutil

    seen = set()
    for p in procs:
        try:
            for c in p.net_connections(kind="inet"):
                if c.status == psutil.CONN_LISTEN:
                    seen.add((c.laddr.ip, c.laddr.port, p.name()))
        except psutil.Error:
            pass
    return seen


def _stop(procs) -> None:
    import psutil

    for p in procs:
        try:
            p.terminate()
        except psutil.Error:
            pass
    _, alive = psutil.wait_procs(procs, timeout=5)
    for p in alive:
        try:
            p.kill()
        except psutil.Error:
            pass
    psutil.wait_procs(alive, timeout=15)


@pytest.fixture
def ray_temp():
    """A short temporary folder for one test's Ray (its unix sockets' paths must stay
    under ~107 characters); every process of that Ray is stopped at the end."""
    d = tempfile.mkdtemp(prefix="agray")
    try:
        yield d
    finally:
        _stop(_ray_session(d))
        shutil.rmtree(d, ignore_errors=True)


def _sweep(args, log: Path, timeout: float = 420, watch=None, until=None):
    """Run train/sweep.py (its own session), polling every 0.3 s: ``watch(procs)`` sees
    its process tree; ``until()`` true ends the wait early (the sweep still runs).
    Returns the process."""
    import psutil

    f = open(log, "a")
    proc = subprocess.Popen([sys.executable, str(SWEEP), *map(str, args)], stdout=f, stderr=subprocess.STDOUT,
                            start_new_session=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    me = psutil.Process(proc.pid)
    t0 = time.time()
    try:
        while proc.poll() is None:
            if time.time() - t0 > timeout:
                os.killpg(proc.pid, signal.SIGKILL)
                pytest.fail(f"the sweep ran past {timeout} s: {log.read_text()[-3000:]}")
            if watch is not None:
                watch(_tree([me]))
            if until is not None and until():
                return proc
            time.sleep(0.3)
    finally:
        f.close()
    return proc


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.slow
def test_a_sweep_of_two_seeds_by_two_grid_points_on_a_local_ray(tmp_path, ray_temp):
    out = tmp_path / "sweep"
    sockets: set = set()
    proc = _sweep(["--config", _config(tmp_path), "--seeds", 2, "--set", "ppo.learning_rate=1.0e-4,3.0e-4",
                   "--out", out, "--num-cpus", 2, "--ray-temp-dir", ray_temp], tmp_path / "sweep.log",
                  watch=lambda procs: sockets.update(_listening(procs)))
    log = (tmp_path / "sweep.log").read_text()
    assert proc.returncode == 0, log[-4000:]
    assert "4 of 4 trial(s) finished" in log
    # Ray's servers (GCS, raylet, workers) listened, and only on loopback
    names = {name for _, _, name in sockets}
    assert "gcs_server" in names and "raylet" in names, sockets
    assert all(_loopback(ip) for ip, _, _ in sockets), sorted(s for s in sockets if not _loopback(s[0]))
    # each trial is a complete run folder of its own grid point and seed
    for i, lr in enumerate((1e-4, 3e-4)):
        for seed in (3, 4):
            run = out / f"p{i}_seed{seed}"
            for name in RUN_FILES:
                assert (run / name).is_file() and (run / name).stat().st_size > 0, (run, name)
            cfg = yaml.safe_load((run / "config.yaml").read_text())
            assert cfg["ppo"]["learning_rate"] == lr and cfg["seed"] == seed
            assert json.loads((run / "final_eval.json").read_text())["training"]["timesteps"] >= 2048
    # the aggregate: finite IQMs and intervals per grid point, over its two seeds
    agg_json = tmp_path / "agg.json"
    r = subprocess.run([sys.executable, str(EVALUATE), str(out), "--episodes", "2", "--reps", "1000", "--json",
                        str(agg_json)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    agg = json.loads(agg_json.read_text())
    assert list(agg["groups"]) == ["ppo.learning_rate=0.0001", "ppo.learning_rate=0.0003"]
    for group in agg["groups"].values():
        assert group["runs"] == 2
        for key in ("fall_rate", "speed_m_s_mean", "cot_mech_mean"):
            m = group[key]
            assert all(math.isfinite(m[k]) for k in ("iqm", "ci_low", "ci_high")), (key, m)
            values = [agg["trials"][t][key] for t in group["trials"]]
            # the IQM of two runs trims none of them: their mean; the interval lies within them
            assert m["iqm"] == pytest.approx(np.mean(values))
            assert min(values) - 1e-12 <= m["ci_low"] <= m["iqm"] <= m["ci_high"] <= max(values) + 1e-12
    # a trial's row is what evaluating its run folder alone gives
    one = tmp_path / "one.json"
    r = subprocess.run([sys.executable, str(EVALUATE), str(out / "p1_seed4"), "--episodes", "2", "--json", str(one)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(one.read_text())["summary"] == agg["trials"]["p1_seed4"]
    for png in ("performance_profile.png", "learning_curves.png"):
        assert (out / png).stat().st_size > 10_000


@pytest.mark.slow
def test_a_killed_sweep_continues_its_unfinished_trial_and_leaves_the_finished_one(tmp_path, ray_temp):
    total = 10240
    cfg = _config(tmp_path, total_timesteps=total, eval={"freq_steps": 512, "episodes": 1})
    out = tmp_path / "sweep"
    args = ["--config", cfg, "--seeds", 2, "--out", out, "--num-cpus", 1, "--ray-temp-dir", ray_temp]
    runs = [out / "p0_seed3", out / "p0_seed4"]

    def newest_checkpoint_steps(run: Path) -> int:
        return max((int(p.stem.split("_")[1]) for p in (run / "checkpoints").glob("ppo_*_steps.zip")), default=0)

    def one_done_one_under_way() -> bool:
        # "under way": at most two checkpoints written. The trainer outlives the kill by the
        # seconds its Ray worker takes to notice (3-4 s measured, at about 1100 steps/s);
        # the 9000 steps still to come keep its last checkpoint short of the total.
        done = [r for r in runs if (r / "final_eval.json").is_file()]
        busy = [r for r in runs if r not in done and 0 < newest_checkpoint_steps(r) <= 1024]
        return len(done) == 1 and len(busy) == 1

    trainers: list = []
    proc = _sweep(args, tmp_path / "sweep.log", until=one_done_one_under_way,
                  watch=lambda procs: trainers.extend(p for p in procs if p not in trainers and "ppo.py" in
                                                      _cmdline(p)))
    assert proc.poll() is None, (tmp_path / "sweep.log").read_text()[-3000:]
    assert trainers, "no train/ppo.py seen under the sweep"
    os.killpg(proc.pid, signal.SIGKILL)  # the driver and its whole process group, at once
    proc.wait(timeout=30)
    import psutil

    _, alive = psutil.wait_procs(trainers, timeout=60)
    assert not alive, "a trial's train/ppo.py outlived the sweep that started it"
    _stop(_ray_session(ray_temp))  # what is left of that Ray, as after a machine's restart
    done, busy = (runs if (runs[0] / "final_eval.json").is_file() else runs[::-1])
    from amputee_gym.training.run_folder import last_checkpoint, load_history

    ck_steps = last_checkpoint(busy)[2]
    assert 0 < ck_steps < total
    before = load_history(busy / "eval" / "evaluations.npz")
    kept = {p: _digest(p) for p in done.rglob("*") if p.is_file() and p.name != ".lock"}

    proc = _sweep(args, tmp_path / "sweep2.log")
    log = (tmp_path / "sweep2.log").read_text()
    assert proc.returncode == 0, log[-4000:]
    assert "2 of 2 trial(s) finished" in log
    # the finished trial: trained once, not a file changed
    assert {p: _digest(p) for p in kept} == kept
    assert (out / "logs" / f"{done.name}.log").read_text().count("=== ") == 1
    # the unfinished one: resumed from its last checkpoint, its history whole
    tlog = (out / "logs" / f"{busy.name}.log").read_text()
    assert tlog.count("=== ") == 2 and f"--resume {busy}" in tlog.split("=== ")[2]
    assert f"ppo_{ck_steps}_steps.zip at {ck_steps} timesteps" in tlog
    after = load_history(busy / "eval" / "evaluations.npz")
    assert after["timesteps"] == list(range(512, total + 1, 512))  # each evaluation once, none lost
    for t, res in zip(before["timesteps"], before["results"]):
        if t <= ck_steps:
            assert after["results"][after["timesteps"].index(t)] == res
    assert json.loads((busy / "final_eval.json").read_text())["training"]["timesteps"] == total
    rows = np.genfromtxt(busy / "monitor" / "env_0.monitor.csv", delimiter=",", names=True, skip_header=1)
    assert np.all(np.diff(rows["run_steps"]) > 0) and rows["run_steps"][-1] <= total


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_a_sweep_joins_a_cluster_started_with_ray_start(tmp_path, ray_temp):
    ray_cli = Path(sys.executable).with_name("ray")
    if not ray_cli.is_file():
        pytest.skip("no ray command beside this Python")
    port = _free_port()
    env = {**os.environ, "RAY_USAGE_STATS_ENABLED": "0", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}
    r = subprocess.run([str(ray_cli), "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
                        "--num-cpus=2", "--include-dashboard=false",
                        "--disable-usage-stats", f"--temp-dir={ray_temp}"], capture_output=True, text=True,
                       timeout=180, env=env)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    head = _ray_session(ray_temp)
    raylets = [p for p in head if _name(p) == "raylet"]
    assert raylets, [p.name() for p in head]
    trainers_on_head: list = []

    def watch(procs) -> None:
        assert not [p for p in procs if _name(p) == "gcs_server"], "the driver started a Ray of its own"
        for p in _tree(raylets):
            if "ppo.py" in _cmdline(p) and p.pid not in trainers_on_head:
                trainers_on_head.append(p.pid)

    out = tmp_path / "sweep"
    proc = _sweep(["--config", _config(tmp_path, total_timesteps=1024), "--seeds", 2, "--out", out, "--address",
                   f"127.0.0.1:{port}"], tmp_path / "sweep.log", watch=watch)
    log = (tmp_path / "sweep.log").read_text()
    assert proc.returncode == 0, log[-4000:]
    assert "2 of 2 trial(s) finished" in log
    assert trainers_on_head, "no trial's train/ppo.py ran under the cluster's raylet"
    sockets = _listening(_ray_session(ray_temp))
    assert {"gcs_server", "raylet"} <= {name for _, _, name in sockets}, sockets
    assert all(_loopback(ip) for ip, _, _ in sockets), sorted(s for s in sockets if not _loopback(s[0]))
    for run in ("p0_seed3", "p0_seed4"):
        assert (out / run / "final_eval.json").is_file()


@pytest.mark.slow
def test_an_optuna_search_draws_its_trials_within_the_ranges(tmp_path, ray_temp):
    out = tmp_path / "search"
    proc = _sweep(["--config", _config(tmp_path, total_timesteps=512), "--search", "optuna", "--trials", 2,
                   "--set", "ppo.learning_rate=1.0e-4..1.0e-3:log", "--set", "ppo.n_epochs=2..3", "--metric",
                   "steps_mean", "--out", out, "--num-cpus", 2, "--ray-temp-dir", ray_temp], tmp_path / "sweep.log")
    log = (tmp_path / "sweep.log").read_text()
    assert proc.returncode == 0, log[-4000:]
    trials = [json.loads(p.read_text()) for p in sorted((out / "trials").glob("*.json"))]
    assert len(trials) == 2
    for t in trials:
        cfg = yaml.safe_load((out / t["name"] / "config.yaml").read_text())
        assert 1e-4 <= cfg["ppo"]["learning_rate"] <= 1e-3 and cfg["ppo"]["n_epochs"] in (2, 3)
        assert cfg["ppo"]["learning_rate"] == t["set"]["ppo.learning_rate"]
        assert (out / t["name"] / "final_eval.json").is_file()


@pytest.mark.parametrize("definition, fragment", [
    (None, "not a sweep's definition"),
    ({"points": [], "trials": []}, "not a sweep's definition (KeyError: 'base')"),
    ({"base": {"name": "b"}, "points": [{"index": 0, "label": "l", "set": {}}],
      "trials": [{"name": "../../outside", "seed": 1, "point": 0}]}, "is not a folder name of the sweep"),
    ({"base": {"name": "b"}, "points": [{"index": 0, "label": "l", "set": {}}],
      "trials": [{"name": "/etc", "seed": 1, "point": 0}]}, "is not a folder name of the sweep"),
])
def test_a_sweep_definition_that_is_not_a_sweeps_is_refused_in_one_line(tmp_path, definition, fragment):
    from amputee_gym.training.aggregate import sweep_trials

    (tmp_path / "sweep.json").write_text(json.dumps(definition))
    with pytest.raises(SystemExit, match=re.escape(fragment)):
        sweep_trials(tmp_path)


def test_set_values_and_configs_have_the_model_files_limits(tmp_path):
    """Deep nesting, alias bombs, repeated keys and files that are not regular files are
    refused in one line, as in a model file, before anything is built."""
    from amputee_gym.training.run_config import read_config

    bomb = "a: &a [x, x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n" \
           "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n" \
           "e: [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\n"
    for text, fragment in (("[" * 200 + "]" * 200, "nested deeper"), ("{a: 1, a: 2}", "a"),
                           ("{" + bomb.replace("\n", ", ").rstrip(", ") + "}", "alias bomb")):
        with pytest.raises(ValueError, match=re.escape(fragment)):
            sw.parse_value(text)
    cfg = tmp_path / "bomb.yaml"
    cfg.write_text(bomb)
    with pytest.raises(SystemExit, match="alias bomb"):
        read_config(cfg)
    with pytest.raises(SystemExit, match="not a regular file"):
        read_config(Path("/dev/zero"))
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    with pytest.raises(SystemExit, match="not a regular file"):
        read_config(fifo)


def test_a_sweep_of_too_many_trials_is_refused_before_anything_starts(tmp_path):
    cfg = _config(tmp_path)
    many = ",".join(f"{1e-5 * (1 + k):.6g}" for k in range(200))
    for extra, fragment in ((["--seeds", "10000000"], "give a number of seeds in [1, 10000]"),
                            (["--seeds", "100", "--set", f"ppo.learning_rate={many}"], "make 20000 trials")):
        r = subprocess.run([sys.executable, str(SWEEP), "--config", str(cfg), "--out", str(tmp_path / "s"), *extra],
                           capture_output=True, text=True, timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})
        assert r.returncode == 1 and fragment in r.stderr and "Traceback" not in r.stderr, r.stderr[-500:]
        assert not (tmp_path / "s").exists()
