"""What a user installs: a wheel with its models and gaits, and rl-zoo3's commands.

Both build or train for real, so they are in the slow tier.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def test_a_wheel_carries_the_models_and_walks_from_outside_the_repo(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(dist),
                    str(ROOT)], check=True, capture_output=True)
    (wheel,) = dist.glob("amputee_gym-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = {p.name for p in (ROOT / "amputee_gym" / "models").glob("*.yaml")}
    assert {f"amputee_gym/models/{n}" for n in shipped} <= names
    assert "amputee_gym/gaits/amputee_walker_powered.json" in names
    assert "amputee_gym/equations/hht_step.c" in names
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "-c", str(ROOT / "constraints.txt"), str(wheel)],
                   check=True, capture_output=True)
    away = tmp_path / "elsewhere"
    away.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["AMPUTEE_GYM_CACHE"] = str(tmp_path / "cache")
    out = subprocess.run([str(venv / "bin" / "amputee-gym"), "passive", "compass_gait", "--steps", "3", "--json", "-"],
                         cwd=away, env=env, capture_output=True, text=True, check=True)
    d = json.loads(out.stdout)
    assert d["model"] == "compass_gait" and d["n_steps"] == 3 and not d["fell"]
    where = subprocess.run([str(py), "-c", "import amputee_gym; print(amputee_gym.__file__)"], cwd=away, env=env,
                           capture_output=True, text=True, check=True).stdout
    assert str(venv) in where  # the installed package, not the source tree
    assert "amputee_gym/py.typed" in names


def test_a_wheel_carries_the_shipped_policies_and_loads_one_from_outside_the_repo(tmp_path):
    """The wheel's own files, unpacked outside the checkout and put first on the path of
    this interpreter (whose SB3 and torch load the model): a shipped policy loads by
    name through the API and walks its env as recorded."""
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", str(dist),
                    str(ROOT)], check=True, capture_output=True)
    (wheel,) = dist.glob("amputee_gym-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for f in ("model.zip", "vecnormalize.json", "config.yaml", "provenance.json", "regression.json"):
        assert f"amputee_gym/policies/trunk_damping_symmetric/{f}" in names
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    away = tmp_path / "elsewhere"
    away.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "VIRTUAL_ENV"}
    env.update(PYTHONPATH=str(site), AMPUTEE_GYM_CACHE=str(tmp_path / "cache"), AMPUTEE_GYM_QUIET="1")
    code = (
        "import json, amputee_gym; from amputee_gym import policies; from amputee_gym.evaluation import evaluate\n"
        "p = policies.load('hip_level'); env = p.make_env()\n"
        "ref = json.loads((p.folder / 'regression.json').read_text())['episodes'][0]\n"
        "ep = evaluate(env, p, [ref['seed']], max_steps=500)['episodes'][0]\n"
        "print(json.dumps({'file': amputee_gym.__file__, 'names': policies.available(), 'env_id': p.env_id,\n"
        "                  'fell': bool(ep['fell']), 'speed': ep['speed_m_s'], 'ref': ref}))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=away, env=env, capture_output=True, text=True, check=True)
    d = json.loads(out.stdout.strip().splitlines()[-1])
    assert d["file"].startswith(str(site))  # the wheel's files, not the checkout
    assert "trunk_damping_symmetric" in d["names"] and d["env_id"] == "AmputeeWalk-v1"
    assert d["fell"] == d["ref"]["fell"] and d["speed"] == pytest.approx(d["ref"]["speed_m_s"], rel=0.02)


@pytest.mark.parametrize("env_id", ["AmputeeWalk-v1", "AmputeeWalkTrunk-v1"])
def test_rl_zoo3_trains_and_enjoys_the_env(tmp_path, env_id):
    # the README's two commands, as written, but for a short training and a short enjoy
    conf = ROOT / "configs" / "zoo" / "ppo.yml"
    common = ["--algo", "ppo", "--env", env_id, "--gym-packages", "amputee_gym"]
    env = dict(os.environ, AMPUTEE_GYM_QUIET="1")
    subprocess.run([sys.executable, "-m", "rl_zoo3.train", *common, "--conf-file", str(conf), "-n", "2048",
                    "--eval-freq", "-1", "--seed", "0"], cwd=tmp_path, env=env, check=True, capture_output=True)
    run = tmp_path / "logs" / "ppo" / f"{env_id}_1"
    assert (run / f"{env_id}.zip").exists() and (run / env_id / "vecnormalize.pkl").exists()
    out = subprocess.run([sys.executable, "-m", "rl_zoo3.enjoy", *common, "-f", "logs/", "--no-render", "-n", "200"],
                         cwd=tmp_path, env=env, check=True, capture_output=True, text=True)
    assert "Loading running average" in out.stdout


@pytest.mark.parametrize("old, new", [("AmputeeWalk-v0", "AmputeeWalk-v1"),
                                      ("AmputeeWalkTrunk-v0", "AmputeeWalkTrunk-v1")])
def test_an_old_env_id_is_refused_naming_the_current_one(old, new):
    """Gymnasium's versioning: an id whose behaviour changed is a new version, and the old
    one is refused with the error that names it."""
    import gymnasium as gym
    from gymnasium.error import DeprecatedEnv

    import amputee_gym  # noqa: F401

    with pytest.raises(DeprecatedEnv, match=f"Please use `{new}` instead"):
        gym.make(old)


def test_the_citation_and_the_changelog_carry_the_package_version():
    import amputee_gym

    root = Path(__file__).resolve().parents[1]
    assert f"version: {amputee_gym.__version__}\n" in (root / "CITATION.cff").read_text()
    assert f"## [{amputee_gym.__version__}]" in (root / "CHANGELOG.md").read_text()
