"""The interleaved bench: its ratio and spread arithmetic against hand computation, the
worker protocol on a fake case, the checks of what a user names (no timing assertions)."""

import io
import json
import shutil

import pytest

from amputee_gym import bench_interleave as bi
from amputee_gym import bench_worker as bw
from amputee_gym.cli import main


def _slice(sim_s, wall_s, env_steps, iters=0, solves=0, cpu_share=1.0):
    return {"env_steps": env_steps, "sim_s": sim_s, "newton_iters": iters, "solver_steps": solves, "wall_s": wall_s,
            "cpu_s": cpu_share * wall_s}


# four rounds; the reference's rate [sim s per wall s] moves by 4x between rounds (load), the case's
# ratio to it is 2, 3, 1.5, 4 in rounds 0..3
ROUNDS = [
    # in round 0 the case had the CPU half of its slice (the other half: another job on its core)
    {"ref": _slice(5.0, 0.5, 500), "case": _slice(10.0, 0.5, 250, iters=750, solves=250, cpu_share=0.5)},  # 10 vs 20
    {"case": _slice(30.0, 0.5, 750, iters=2000, solves=750), "ref": _slice(10.0, 0.5, 1000)},  # 20 vs 60
    {"ref": _slice(5.0, 0.5, 500), "case": _slice(7.5, 0.5, 200, iters=500, solves=200)},     # 10 vs 15
    {"case": _slice(40.0, 0.25, 1000, iters=2500, solves=1000), "ref": _slice(10.0, 0.25, 1000)},  # 40 vs 160
]


def test_ratio_median_quartiles_and_extremes_match_hand_computation():
    s = bi.summarize(ROUNDS, ["ref"])
    q = s["cases"]["case"]["ratios"]["ref"]["sim_s"]
    # sorted ratios 1.5, 2, 3, 4: median (2 + 3) / 2; quartiles by linear interpolation at
    # positions 0.75 and 2.25 of the order statistics: 1.5 + 0.75 * 0.5 and 3 + 0.25 * 1
    assert q["median"] == pytest.approx(2.5)
    assert q["q25"] == pytest.approx(1.875)
    assert q["q75"] == pytest.approx(3.25)
    assert q["iqr"] == pytest.approx(1.375)
    assert (q["min"], q["max"], q["n"]) == (pytest.approx(1.5), pytest.approx(4.0), 4)
    # env steps per wall s: case 500, 1500, 400, 4000 against ref 1000, 2000, 1000, 4000
    e = s["cases"]["case"]["ratios"]["ref"]["env_steps"]
    assert e["median"] == pytest.approx((0.5 + 0.75) / 2)
    assert (e["min"], e["max"]) == (pytest.approx(0.4), pytest.approx(1.0))
    # per CPU second: round 0's ratio is 4 (the case's CPU time was half its wall time), the others as above
    c = s["cases"]["case"]["ratios"]["ref"]["sim_s_per_cpu_s"]
    assert (c["median"], c["min"], c["max"]) == (pytest.approx(3.5), pytest.approx(1.5), pytest.approx(4.0))


def test_absolute_figures_match_hand_computation():
    c = bi.summarize(ROUNDS, ["ref"])["cases"]["case"]
    # per-slice rates 20, 60, 15, 160 sim s per wall s: median (20 + 60) / 2
    assert c["sim_s_per_wall_s"]["median"] == pytest.approx(40.0)
    assert c["env_steps_per_s"]["median"] == pytest.approx((500 + 1500) / 2)
    assert c["pooled_sim_s_per_wall_s"] == pytest.approx(87.5 / 1.75)
    assert c["sim_s_per_cpu_s"]["median"] == pytest.approx((40.0 + 60.0) / 2)  # 40, 60, 15, 160
    assert c["env_steps"] == 2200 and c["wall_s"] == pytest.approx(1.75)
    assert c["newton_iters_per_solver_step"] == pytest.approx(5750 / 2200)
    assert c["newton_iters_per_env_step"] == pytest.approx(5750 / 2200)
    ref = bi.summarize(ROUNDS, ["ref"])["cases"]["ref"]
    assert ref["newton_iters_per_solver_step"] is None  # no solver: no figure, not a zero
    assert ref["ratios"] == {}  # no ratio of a case to itself


def test_round_order_gives_each_case_each_place_once_in_n_rounds():
    names = ["A", "B", "C"]
    orders = [bi.round_order(names, r) for r in range(3)]
    assert orders == [["A", "B", "C"], ["B", "C", "A"], ["C", "A", "B"]]
    assert bi.round_order(names, 4) == ["B", "C", "A"]


def test_worker_serve_answers_slices_and_stops_at_quit():
    case = bw.FakeCase(work=10, control_dt_s=0.01, iters_per_step=3)
    requests = io.StringIO('{"cmd": "slice", "seconds": 0.001}\n{"cmd": "slice", "seconds": 0.0}\n'
                           '{"cmd": "quit"}\n{"cmd": "slice", "seconds": 1.0}\n')
    replies = io.StringIO()
    bw.serve(case, requests, replies)
    out = [json.loads(x) for x in replies.getvalue().splitlines()]
    assert len(out) == 2  # nothing after quit
    for r in out:
        assert r["env_steps"] >= 1
        assert r["sim_s"] == pytest.approx(0.01 * r["env_steps"])
        assert r["newton_iters"] == 3 * r["env_steps"] and r["solver_steps"] == r["env_steps"]
    assert out[0]["wall_s"] >= 0.001


def test_worker_rejects_an_unknown_request_and_factory():
    with pytest.raises(ValueError, match="unknown request 'go'"):
        bw.serve(bw.FakeCase(), io.StringIO('{"cmd": "go"}\n'), io.StringIO())
    with pytest.raises(ValueError, match="module:attribute"):
        bw.resolve_factory("no_such_factory")


@pytest.fixture
def fakes():
    bi.register_case("fake light", "fake_case", {"work": 50, "control_dt_s": 0.01, "iters_per_step": 3})
    bi.register_case("fake heavy", "fake_case", {"work": 200, "control_dt_s": 0.02, "iters_per_step": 2})
    bi.register_case("fake failing", "fake_case", {"fail_after": 1})
    yield
    for n in ("fake light", "fake heavy", "fake failing"):
        bi.CASES.pop(n)


def test_interleaved_run_of_two_fake_workers(fakes):
    r = bi.run_interleaved(["fake light", "fake heavy"], rounds=3, slice_s=0.05, warmup_steps=5,
                           references=["fake light"])
    assert len(r["slices"]) == 3
    # the order alternates: the first case of round r is names[r % 2]
    assert [min(rd, key=lambda n: rd[n]["order"]) for rd in r["slices"]] == ["fake light", "fake heavy", "fake light"]
    for rd in r["slices"]:
        assert set(rd) == {"fake light", "fake heavy"}
        h = rd["fake heavy"]
        assert h["sim_s"] == pytest.approx(0.02 * h["env_steps"]) and h["newton_iters"] == 2 * h["env_steps"]
        assert h["wall_s"] >= 0.05
    c = r["cases"]["fake heavy"]
    assert c["newton_iters_per_solver_step"] == pytest.approx(2.0)
    assert c["ratios"]["fake light"]["sim_s"]["n"] == 3
    meta = r["case_specs"]["fake heavy"]["meta"]
    assert meta["fake"] and meta["warmup_steps"] >= 5
    json.dumps(r, allow_nan=False)  # strict JSON
    assert "fake heavy" in bi.format_table(r)


def test_a_failing_worker_is_named_with_its_error(fakes):
    with pytest.raises(bi.BenchError, match="'fake failing'.*fake case failed on purpose"):
        bi.run_interleaved(["fake light", "fake failing"], rounds=2, slice_s=0.05, warmup_steps=0)


def test_baseline_tree_must_be_a_checkout(tmp_path):
    with pytest.raises(bi.BenchError, match="not a directory"):
        bi.check_tree(tmp_path / "missing")
    (tmp_path / "file").write_text("x")
    with pytest.raises(bi.BenchError, match="not a directory"):
        bi.check_tree(tmp_path / "file")
    with pytest.raises(bi.BenchError, match="holds no amputee_gym/__init__.py"):
        bi.check_tree(tmp_path)
    (tmp_path / "amputee_gym").mkdir()
    (tmp_path / "amputee_gym" / "__init__.py").write_text("")
    assert bi.check_tree(tmp_path) == tmp_path.resolve()
    with pytest.raises(bi.BenchError, match="give the directory"):
        bi.check_tree("")


def test_cli_names_the_bad_option(tmp_path, capsys):
    assert main(["bench", "--interleave", "--baseline-tree", str(tmp_path)]) == 2
    assert "--baseline-tree" in capsys.readouterr().err
    assert main(["bench", "--interleave", "--case", "no such case"]) == 2
    assert "is not registered; valid:" in capsys.readouterr().err
    assert main(["bench", "--interleave", "--case", bi.BASELINE_HIP]) == 2
    assert "give --baseline-tree" in capsys.readouterr().err
    assert main(["bench", "--baseline-tree", str(tmp_path)]) == 2
    assert "add --interleave" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["bench", "--interleave", "--slice", "0"])
    assert "--slice 0" in capsys.readouterr().err


@pytest.mark.slow
def test_baseline_worker_imports_the_package_of_its_tree(tmp_path, capsys):
    """A baseline case runs the code of --baseline-tree (here a copy of this tree), the others this tree's."""
    shutil.copytree(bi.current_tree() / "amputee_gym", tmp_path / "amputee_gym",
                    ignore=shutil.ignore_patterns("__pycache__"))
    out = tmp_path / "bench.json"
    assert main(["bench", "--interleave", "--rounds", "2", "--slice", "0.1", "--warmup-steps", "20",
                 "--case", bi.HIP, "--case", bi.BASELINE_HIP, "--baseline-tree", str(tmp_path),
                 "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    specs = d["case_specs"]
    assert specs[bi.BASELINE_HIP]["meta"]["amputee_gym_dir"] == str(tmp_path.resolve())
    assert specs[bi.HIP]["meta"]["amputee_gym_dir"] == str(bi.current_tree())
    for n in (bi.HIP, bi.BASELINE_HIP):
        assert specs[n]["meta"]["control_dt_s"] == 0.02 and specs[n]["meta"]["sim_dt_s"] == 0.002
        assert d["cases"][n]["newton_iters_per_solver_step"] >= 1.0
    assert d["cases"][bi.HIP]["ratios"][bi.BASELINE_HIP]["sim_s"]["n"] == 2
    assert d["trees"]["baseline"] == {"dir": str(tmp_path.resolve()), "commit": None}  # not a git checkout


def test_a_case_in_a_python_of_its_own_is_refused_without_it_naming_the_variable(monkeypatch):
    from amputee_gym.bench_interleave import ENVPOOL_PYTHON_VAR, BenchError, check_cases

    monkeypatch.delenv(ENVPOOL_PYTHON_VAR, raising=False)
    with pytest.raises(BenchError, match=f"set {ENVPOOL_PYTHON_VAR} to that venv's bin/python"):
        check_cases(["EnvPool Walker2d-v4, 8 envs, 1 thread"], None)
    monkeypatch.setenv(ENVPOOL_PYTHON_VAR, "/no/such/python")
    with pytest.raises(BenchError, match="/no/such/python"):
        check_cases(["EnvPool Walker2d-v4, 8 envs, 2 threads"], None)
