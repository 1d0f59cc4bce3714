"""The recorded reference runs (``tests/reference_runs.py``) still hold.

A regression guard: the env rollouts must match bit for bit, since a change of
structure changes no floating-point operation of the physics, the observation or the
reward. The passive
walks' JSON must match bit for bit too. The limit cycles' fixed points and Floquet
multipliers must match within 10x the shooting tolerance (Newton on the Poincaré map
stops at 1e-8 on the section state, so 1e-7), since a shooting run may take another
path to the same fixed point.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import reference_runs as rr

SHOOTING_TOL = 1e-8  # find_limit_cycle's default tol


@pytest.mark.parametrize("case", list(rr.ENV_CASES))
def test_env_rollout_matches_the_recording(case):
    mode, weights = rr.ENV_CASES[case]
    ref = rr.load_rollout(case)
    run = rr.env_rollout(mode, weights)
    np.testing.assert_array_equal(np.array(run["obs"]), ref["obs"])
    np.testing.assert_array_equal(np.array(run["reward"]), ref["reward"])
    np.testing.assert_array_equal(np.array(run["terminated"]), ref["terminated"])
    np.testing.assert_array_equal(np.array(run["truncated"]), ref["truncated"])
    np.testing.assert_array_equal(np.array(run["info"]), ref["info"])
    names = [str(n) for n in ref["term_names"]]
    assert sorted({k for t in run["terms"] for k in t}) == names
    terms = np.array([[t.get(k, np.nan) for k in names] for t in run["terms"]])
    np.testing.assert_array_equal(terms, ref["terms"])
    assert run["events"] == ref["events"]
    assert run["termination"] == ref["termination"]


def _same(got, ref, rel: float, path: str = "") -> None:
    """``got`` equals ``ref`` in structure, strings, integers and flags, and in floats
    to ``rel`` relative."""
    if isinstance(ref, dict):
        assert isinstance(got, dict) and sorted(got) == sorted(ref), path
        for k in ref:
            _same(got[k], ref[k], rel, f"{path}.{k}")
    elif isinstance(ref, list):
        assert isinstance(got, list) and len(got) == len(ref), path
        for i, (g, r) in enumerate(zip(got, ref)):
            _same(g, r, rel, f"{path}[{i}]")
    elif isinstance(ref, float) and not isinstance(ref, bool):
        assert got == pytest.approx(ref, rel=rel, abs=0.0), path
    else:
        assert got == ref, path


@pytest.mark.parametrize("walker", rr.WALKERS)
def test_passive_walk_matches_the_recording(walker):
    # bit for bit, but for the cost of transport: walk() divides by Model.total_mass,
    # summed in node order (70.125 kg for the amputee walker), and the recording divided
    # by the sum in element order (70.12499999999999 kg): 1 ulp
    ref = json.loads((rr.DATA / f"passive_{walker}.json").read_text())
    got = rr.cli_json("passive", walker, "--steps", str(rr.PASSIVE_STEPS))
    assert got["cost_of_transport"] == pytest.approx(ref.pop("cost_of_transport"), rel=1e-12, abs=0.0)
    got.pop("cost_of_transport")
    _same(got, ref, rel=0.0)


@pytest.mark.parametrize("walker", rr.WALKERS)
def test_limit_cycle_matches_the_recording(walker):
    ref = json.loads((rr.DATA / f"limit_cycle_{walker}.json").read_text())
    got = rr.cli_json("limit-cycle", walker)
    assert got["period_steps"] == ref["period_steps"] and got["stable"] == ref["stable"]
    tol = 10 * SHOOTING_TOL
    for name, r in ref["section_state"].items():
        g = got["section_state"][name]
        for k in r:
            assert g[k] == pytest.approx(r[k], abs=tol), (name, k)
    # multipliers are eigenvalues of a finite-difference Jacobian: compared as a set
    mr = sorted(abs(complex(*m)) for m in ref["floquet_multipliers"])
    mg = sorted(abs(complex(*m)) for m in got["floquet_multipliers"])
    np.testing.assert_allclose(mg, mr, atol=tol)
    assert got["speed_m_s"] == pytest.approx(ref["speed_m_s"], abs=tol)
