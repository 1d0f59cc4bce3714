"""The shipped reference policies (``amputee_gym/policies/NAME/``) still do what they did when
they shipped: on the 3 seeds of 10 s that ``scripts/ship_policy.py`` recorded, the
same falls exactly and the same speed within 2 %. A physics change that breaks a
shipped policy fails here."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from amputee_gym.policies import SHIPPED_DIR

ROOT = Path(__file__).resolve().parents[1]
POLICIES = sorted(p for p in SHIPPED_DIR.iterdir() if (p / "regression.json").exists())


def test_policies_ship_what_they_need():
    assert {p.name for p in POLICIES} >= {"damping_slope_steps", "hip_level", "trunk_damping", "trunk_person"}
    for p in POLICIES:
        for f in ("model.zip", "vecnormalize.json", "config.yaml", "evaluation.json", "provenance.json"):
            assert (p / f).is_file(), p / f
            assert (p / f).stat().st_size < 1 << 20  # each well under 1 MB
        prov = json.loads((p / "provenance.json").read_text())
        assert len(prov["commit"]) == 40 and "train/ppo.py" in prov["command"] and prov["seed"] is not None


@pytest.mark.parametrize("policy", POLICIES, ids=[p.name for p in POLICIES])
def test_a_shipped_policy_reproduces_its_recorded_outcome(policy):
    from scripts.ship_policy import regression_record

    ref = json.loads((policy / "regression.json").read_text())
    got = regression_record(policy.name)  # by name, through amputee_gym.policies.load
    assert got["seeds"] == ref["seeds"] and got["seconds"] == ref["seconds"]
    for g, r in zip(got["episodes"], ref["episodes"]):
        assert g["fell"] == r["fell"], (policy.name, r["seed"])
        assert g["speed_m_s"] == pytest.approx(r["speed_m_s"], rel=0.02), (policy.name, r["seed"])
