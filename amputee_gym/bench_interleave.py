"""``amputee-gym bench --interleave``: throughput cases in short alternating slices.

Each case runs in its own long-lived worker process (:mod:`amputee_gym.bench_worker`),
built and warmed up before any timing. The parent then asks the workers in turn for
a slice of ``slice_s`` wall seconds of env steps, one worker at a time (the others
wait on their pipes), for ``rounds`` rounds, the order rotated by one case each
round (A B C, B C A, C A B, ...). A change of load on the machine then hits every
case alike, and a ratio is taken within a round: case rate / reference rate, from
slices a second apart. The report gives, for each case against each reference (by
default Walker2d-v5 and the baseline checkout's default env), the median of the
per-round ratios with their interquartile range and their minimum and maximum, and
the absolute figures beside them.

A case is a name in :data:`CASES`, mapped to a :class:`CaseSpec`: the factory the
worker calls (see :mod:`amputee_gym.bench_worker` for what it must return), its
keyword arguments, and the checkout it runs in (``"current"``: the tree this module
is in; ``"baseline"``: the ``--baseline-tree`` directory, first on the worker's
``PYTHONPATH``). :func:`register_case` adds one.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

#: the reference every case is compared with
WALKER2D = "Walker2d-v5"
#: the default env, in the current tree and in the baseline tree
HIP = "AmputeeWalk-v1 hip"
TRUNK = "AmputeeWalkTrunk-v1 body"
MUSCLE = "AmputeeWalkTrunk-v1 muscle excitations"
REFLEX = "AmputeeWalkTrunk-v1 muscle, reflex person"
BASELINE_MUSCLE = "baseline AmputeeWalkTrunk-v1 muscle excitations"
BASELINE_REFLEX = "baseline AmputeeWalkTrunk-v1 muscle, reflex person"
BASELINE_HIP = "baseline AmputeeWalk-v1 hip"
BASELINE_TRUNK = "baseline AmputeeWalkTrunk-v1 body"
#: the control period [s] and solver step [s] of our envs' cases (a finer step cannot buy the figure)
CONTROL_DT_S = 0.02
SIM_DT_S = 0.002
#: a slice's wall time [s] and the rounds' bounds the CLI accepts
SLICE_RANGE_S = (0.05, 10.0)
MAX_ROUNDS = 1000
MAX_WARMUP_STEPS = 100_000
TREES = ("current", "baseline")


@dataclass(frozen=True)
class CaseSpec:
    """A bench case: ``factory`` (a name in ``bench_worker.FACTORIES`` or ``module:attribute``)
    called with ``kwargs`` in a worker whose ``amputee_gym`` is that of ``tree``."""

    factory: str
    kwargs: dict = field(default_factory=dict)
    tree: str = "current"
    description: str = ""
    #: the environment variable naming the Python the case runs in (a peer's own venv), or
    #: None: this Python
    python_var: str | None = None

    def python(self) -> str | None:
        """The case's interpreter: this one, or the one its :attr:`python_var` names."""
        if self.python_var is None:
            return None
        path = os.environ.get(self.python_var)
        if not path or not Path(path).is_file() or not os.access(path, os.X_OK):
            raise BenchError(f"this case runs in a Python of its own: set {self.python_var} to that venv's "
                             f"bin/python (now {_shown(repr(path))}); docs/performance.md shows how to make it")
        return path


CASES: dict[str, CaseSpec] = {}


def register_case(name: str, factory: str, kwargs: dict | None = None, tree: str = "current",
                  description: str = "", python_var: str | None = None) -> None:
    """Add (or replace) the bench case ``name``; ``kwargs`` must be JSON-serialisable;
    ``python_var``: the environment variable naming the Python it runs in (None: this one)."""
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"case name {name!r}: give a non-empty string")
    if tree not in TREES:
        raise ValueError(f"case {name!r}: tree={tree!r}; valid: {TREES}")
    json.dumps(kwargs or {})  # the worker receives them as JSON
    CASES[name] = CaseSpec(factory, dict(kwargs or {}), tree, description, python_var)


_OUR_KWARGS = {"control_dt": CONTROL_DT_S, "sim_dt": SIM_DT_S}
register_case(WALKER2D, "gym_case", {"env_id": "Walker2d-v5"},
              description="gymnasium's MuJoCo Walker2d-v5, random actions in ±0.2")
register_case(HIP, "gym_case", {"env_id": "AmputeeWalk-v1", "env_kwargs": dict(_OUR_KWARGS, action_mode="hip")},
              description="the default env, hip mode, control_dt 20 ms, sim_dt 2 ms, random actions in ±0.2")
register_case(TRUNK, "gym_case",
              {"env_id": "AmputeeWalkTrunk-v1", "env_kwargs": dict(_OUR_KWARGS, action_mode="body")},
              description="the trunk walker, body mode, control_dt 20 ms, sim_dt 2 ms, random actions in ±0.2")
register_case(MUSCLE, "gym_case",
              {"env_id": "AmputeeWalkTrunk-v1",
               "env_kwargs": dict(_OUR_KWARGS, model="amputee_walker_muscle", action_mode="excitations")},
              description="the muscle walker, excitations mode (10 Hill muscles, their step compiled), control_dt "
                          "20 ms, sim_dt 2 ms, random actions in ±0.2 (excitations 0.4-0.6)")
_REFLEX_KWARGS = dict(_OUR_KWARGS, model="amputee_walker_muscle", action_mode="damping", person="reflex")
register_case(REFLEX, "gym_case", {"env_id": "AmputeeWalkTrunk-v1", "env_kwargs": _REFLEX_KWARGS},
              description="the muscle walker, damping mode, the reflex person (published gains) setting the "
                          "excitations each solver step, random damping actions in ±0.2")
for _name, _kw in ((BASELINE_MUSCLE, dict(_OUR_KWARGS, model="amputee_walker_muscle", action_mode="excitations")),
                   (BASELINE_REFLEX, _REFLEX_KWARGS)):
    register_case(_name, "gym_case", {"env_id": "AmputeeWalkTrunk-v1", "env_kwargs": _kw}, tree="baseline",
                  description=f"the baseline checkout's {_name.removeprefix('baseline ')}, same settings")
register_case(BASELINE_HIP, "gym_case",
              {"env_id": "AmputeeWalk-v1", "env_kwargs": dict(_OUR_KWARGS, action_mode="hip")}, tree="baseline", description="the baseline checkout's default env, same settings")
register_case(BASELINE_TRUNK, "gym_case",
              {"env_id": "AmputeeWalkTrunk-v1", "env_kwargs": dict(_OUR_KWARGS, action_mode="body")},
              tree="baseline", description="the baseline checkout's trunk walker, same settings")

for _name, _env, _mode in (("AmputeeWalk-v1 hip", "AmputeeWalk-v1", "hip"),
                           ("AmputeeWalkTrunk-v1 body", "AmputeeWalkTrunk-v1", "body")):
    register_case(f"{_name} simplified", "gym_case",
                  {"env_id": _env, "env_kwargs": dict(_OUR_KWARGS, action_mode=_mode, solver={"newton": "simplified"})},
                  description=f"{_name} with simplified Newton (solver={{'newton': 'simplified'}})")

for _name, _env, _mode in (("AmputeeWalk-v1 hip", "AmputeeWalk-v1", "hip"),
                           ("AmputeeWalkTrunk-v1 body", "AmputeeWalkTrunk-v1", "body")):
    for _threads in (1, 2):
        register_case(f"{_name}, BatchedVecEnv 8 envs, {_threads} thread{'s' if _threads > 1 else ''}",
                      "batched_case", {"env_id": _env, "env_kwargs": dict(_OUR_KWARGS, action_mode=_mode),
                                       "n_envs": 8, "threads": _threads},
                      description=f"{_name}: 8 envs in one BatchedVecEnv, their compiled steps on {_threads} "
                                  "C thread(s)")
    register_case(f"{_name}, BatchedVecEnv 8 envs, 1 thread, training info", "batched_case",
                  {"env_id": _env, "env_kwargs": dict(_OUR_KWARGS, action_mode=_mode, info_keys=["distance_m"]),
                   "n_envs": 8, "threads": 1},
                  description=f"{_name}: 8 envs in one BatchedVecEnv on 1 C thread, each step's info only the "
                              "training envs' (info_keys=['distance_m'])")

#: the environment variable naming the Python with EnvPool (a venv of its own:
#: docs/performance.md, "EnvPool, the batched peer")
ENVPOOL_PYTHON_VAR = "AMPUTEE_GYM_ENVPOOL_PYTHON"
for _threads in (1, 2):
    register_case(f"EnvPool Walker2d-v4, 8 envs, {_threads} thread{'s' if _threads > 1 else ''}", "envpool_case",
                  {"task_id": "Walker2d-v4", "n_envs": 8, "threads": _threads},
                  description=f"EnvPool's Walker2d-v4 (MuJoCo in C++), 8 envs a batch on {_threads} thread(s), "
                              "random actions in ±0.2, in the Python that $AMPUTEE_GYM_ENVPOOL_PYTHON names",
                  python_var=ENVPOOL_PYTHON_VAR)

#: the environment variable naming the Python with MyoSuite 3.0.0 (a venv of its own, with
#: the MuJoCo it pins), whose cases are judged against that venv's own Walker2d-v5
MYOSUITE_PYTHON_VAR = "AMPUTEE_GYM_MYOSUITE_PYTHON"
MYOSUITE_WALKER2D = "Walker2d-v5 (MyoSuite's venv)"
register_case(MYOSUITE_WALKER2D, "gym_case", {"env_id": "Walker2d-v5"},
              description="gymnasium's MuJoCo Walker2d-v5 in MyoSuite's venv (its MuJoCo), random actions in ±0.2",
              python_var=MYOSUITE_PYTHON_VAR)
for _myo, _what in (("myoLegWalk-v0", "80 muscles"), ("myoChallengeOslRunFixed-v0", "the OSL prosthesis")):
    register_case(f"MyoSuite {_myo}", "gym_case", {"env_id": _myo},
                  description=f"MyoSuite 3.0.0's {_myo} ({_what}), random actions in ±0.2, in the Python that "
                              "$AMPUTEE_GYM_MYOSUITE_PYTHON names",
                  python_var=MYOSUITE_PYTHON_VAR)

#: the cases run when none are named (the baseline's where a baseline tree is given)
DEFAULT_CASES = (WALKER2D, HIP, TRUNK)


class BenchError(ValueError):
    """A bench request that cannot run (a bad tree, an unknown case, a worker that failed)."""


def _shown(text: str) -> str:
    return text if len(text) <= 200 else text[:200] + "..."


def check_tree(path: str | os.PathLike) -> Path:
    """``path`` resolved, if it is a directory holding ``amputee_gym/__init__.py`` (a checkout of this code)."""
    text = os.fspath(path)
    if not text or "\0" in text:
        raise BenchError(f"--baseline-tree {text!r}: give the directory of a checkout of amputee_gym")
    p = Path(text).expanduser()
    if not p.is_dir():
        raise BenchError(f"--baseline-tree {_shown(text)}: not a directory; give the directory of a checkout "
                         "of amputee_gym (the folder holding amputee_gym/__init__.py)")
    if not (p / "amputee_gym" / "__init__.py").is_file():
        raise BenchError(f"--baseline-tree {_shown(text)}: holds no amputee_gym/__init__.py; give the top "
                         "folder of a checkout of amputee_gym")
    return p.resolve()


def current_tree() -> Path:
    """The checkout this module was imported from (the folder holding amputee_gym/)."""
    return Path(__file__).resolve().parent.parent


def tree_commit(tree: Path) -> str | None:
    """The git commit checked out in ``tree`` (a ``+`` appended where its tracked files differ), else None."""
    try:
        head = subprocess.run(["git", "-C", str(tree), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=30)
        dirty = subprocess.run(["git", "-C", str(tree), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if head.returncode != 0:
        return None
    return head.stdout.strip() + ("+" if dirty.stdout.strip() else "")


def check_cases(names: Sequence[str], baseline_tree: Path | None) -> list[str]:
    """``names`` if each is a registered case, all distinct, and a baseline tree is given for baseline cases."""
    out = []
    for n in names:
        if n not in CASES:
            raise BenchError(f"bench case {_shown(repr(n))} is not registered; valid: {sorted(CASES)}")
        CASES[n].python()  # a case's own Python is there before any worker starts
        if CASES[n].tree == "baseline" and baseline_tree is None:
            raise BenchError(f"bench case {n!r} runs in the baseline checkout: give --baseline-tree DIR")
        if n in out:
            raise BenchError(f"bench case {n!r} named twice")
        out.append(n)
    if len(out) < 1:
        raise BenchError("give at least one bench case")
    return out


class Worker:
    """One case's process: started with its spec, ready once warmed up, then asked for slices."""

    def __init__(self, name: str, spec: CaseSpec, tree: Path, warmup_steps: int,
                 python: str | None = None):
        self.name = name
        self._err = tempfile.TemporaryFile(mode="w+")
        env = dict(os.environ, PYTHONPATH=str(tree), AMPUTEE_GYM_QUIET="1")
        arg = json.dumps({"factory": spec.factory, "kwargs": spec.kwargs, "warmup_steps": int(warmup_steps)})
        script = Path(__file__).resolve().with_name("bench_worker.py")
        # -P: the script's folder (amputee_gym/) is not put on sys.path, so ``tree`` decides the package
        self.proc = subprocess.Popen([python or sys.executable, "-P", str(script), arg], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self._err, text=True, env=env,
                                     cwd=str(tree))
        self.meta: dict = {}

    def _read(self) -> dict:
        line = self.proc.stdout.readline()
        try:
            msg = json.loads(line) if line.strip() else None
        except json.JSONDecodeError:
            msg = {"error": f"not a protocol message: {_shown(line.strip())!r}"}
        if msg is None or "error" in msg:
            if msg is not None and "not a protocol message" in msg["error"]:
                self.proc.kill()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
            self._err.seek(0)
            tail = self._err.read()[-3000:]
            what = msg["error"] if msg else f"exited with status {self.proc.returncode}"
            raise BenchError(f"bench case {self.name!r}: the worker failed ({what}); its stderr ends:\n{tail}")
        return msg

    def wait_ready(self) -> dict:
        """Block until the worker has built and warmed up its case; its meta data."""
        self.meta = self._read()["meta"]
        return self.meta

    def slice(self, seconds: float) -> dict:
        """One timed slice of about ``seconds`` wall seconds: the worker's counts and its own wall time [s]."""
        self.proc.stdin.write(json.dumps({"cmd": "slice", "seconds": seconds}) + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        """Ask the worker to quit; kill it if it does not within 30 s."""
        try:
            if self.proc.poll() is None:
                self.proc.stdin.write(json.dumps({"cmd": "quit"}) + "\n")
                self.proc.stdin.flush()
                self.proc.wait(timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            self.proc.kill()
            self.proc.wait()
        finally:
            self._err.close()


def round_order(names: Sequence[str], r: int) -> list[str]:
    """The order of round ``r``: ``names`` rotated left by ``r``, so each case takes each place in turn."""
    k = r % len(names)
    return list(names[k:]) + list(names[:k])


def _quantiles(values: Sequence[float]) -> dict[str, float | None]:
    """Median, quartiles (linear interpolation between order statistics) and extremes of ``values``."""
    import numpy as np

    v = np.asarray([x for x in values if x is not None], dtype=float)
    if v.size == 0:
        return {"median": None, "q25": None, "q75": None, "iqr": None, "min": None, "max": None, "n": 0}
    q25, med, q75 = (float(x) for x in np.percentile(v, [25, 50, 75]))
    return {"median": med, "q25": q25, "q75": q75, "iqr": q75 - q25, "min": float(v.min()), "max": float(v.max()),
            "n": int(v.size)}


#: the ratios reported: name -> (count, time) keys of a slice
RATIO_KINDS = {"sim_s": ("sim_s", "wall_s"), "env_steps": ("env_steps", "wall_s"),
               "sim_s_per_cpu_s": ("sim_s", "cpu_s")}


def _rate(s: dict, kind: str) -> float | None:
    num, den = RATIO_KINDS[kind]
    t = s.get(den)
    return s[num] / t if t else None


def summarize(rounds: Sequence[dict[str, dict]], references: Sequence[str]) -> dict[str, Any]:
    """Per-case figures and per-round ratios from ``rounds`` (one ``{case: slice}`` per round, a slice
    holding env_steps, sim_s, newton_iters, solver_steps, wall_s [s] and cpu_s [s], the worker's CPU time),
    against each of ``references``; a ratio of one round is (case rate) / (reference rate) in that round."""
    names = list(rounds[0]) if rounds else []
    cases: dict[str, Any] = {}
    for n in names:
        sl = [r[n] for r in rounds if n in r]
        wall = sum(s["wall_s"] for s in sl)
        steps = sum(s["env_steps"] for s in sl)
        iters = sum(s["newton_iters"] for s in sl)
        solves = sum(s["solver_steps"] for s in sl)
        c: dict[str, Any] = {
            "slices": len(sl),
            "wall_s": wall,
            "env_steps": steps,
            "sim_s": sum(s["sim_s"] for s in sl),
            "sim_s_per_wall_s": _quantiles([_rate(s, "sim_s") for s in sl]),
            "env_steps_per_s": _quantiles([_rate(s, "env_steps") for s in sl]),
            "sim_s_per_cpu_s": _quantiles([_rate(s, "sim_s_per_cpu_s") for s in sl]),
            "pooled_sim_s_per_wall_s": sum(s["sim_s"] for s in sl) / wall if wall > 0 else None,
            "pooled_env_steps_per_s": steps / wall if wall > 0 else None,
            "newton_iters_per_solver_step": iters / solves if solves else None,
            "newton_iters_per_env_step": iters / steps if solves and steps else None,
            "solver_steps_per_env_step": solves / steps if solves and steps else None,
            "ratios": {},
        }
        for ref in references:
            if ref == n or ref not in names:
                continue
            both = [r for r in rounds if n in r and ref in r]
            c["ratios"][ref] = {
                key: _quantiles([(_rate(r[n], key) or 0.0) / _rate(r[ref], key) if _rate(r[ref], key) else None
                                 for r in both])
                for key in RATIO_KINDS}
        cases[n] = c
    return {"cases": cases, "references": [r for r in references if r in names]}


def run_interleaved(names: Sequence[str], rounds: int = 20, slice_s: float = 0.5, warmup_steps: int = 300,
                    baseline_tree: str | os.PathLike | None = None, references: Sequence[str] = (),
                    progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run the cases ``names`` interleaved for ``rounds`` rounds of one ``slice_s`` slice each; the summary
    (:func:`summarize`, against Walker2d-v5, the baseline's default env and ``references``) and every slice."""
    say = progress or (lambda _m: None)
    base = check_tree(baseline_tree) if baseline_tree is not None else None
    names = check_cases(names, base)
    for r in references:
        if r not in names:
            raise BenchError(f"--versus {_shown(repr(r))}: not among the cases run; valid: {names}")
    refs = [r for r in (WALKER2D, BASELINE_HIP, *references) if r in names]
    refs = list(dict.fromkeys(refs))
    if not 1 <= rounds <= MAX_ROUNDS:
        raise BenchError(f"rounds={rounds}: give a whole number in [1, {MAX_ROUNDS}]")
    lo, hi = SLICE_RANGE_S
    if not lo <= slice_s <= hi:
        raise BenchError(f"slice_s={slice_s}: give a slice of [{lo:g}, {hi:g}] wall seconds")
    trees = {"current": current_tree(), "baseline": base}
    workers: dict[str, Worker] = {}
    try:
        for n in names:  # one at a time: a worker's build and warm-up has the machine to itself
            say(f"starting and warming up {n}")
            w = Worker(n, CASES[n], trees[CASES[n].tree], warmup_steps, CASES[n].python())
            workers[n] = w
            w.wait_ready()
        log: list[dict[str, dict]] = []
        for r in range(rounds):
            order = round_order(names, r)
            log.append({n: workers[n].slice(slice_s) for n in order})
            if (r + 1) % max(1, rounds // 10) == 0 or r + 1 == rounds:
                say(f"round {r + 1}/{rounds}")
    finally:
        for w in workers.values():
            w.close()
    out = summarize(log, refs)
    out["trees"] = {k: {"dir": str(t), "commit": tree_commit(t)} for k, t in trees.items()
                    if t is not None and any(CASES[n].tree == k for n in names)}
    out["settings"] = {"rounds": rounds, "slice_s": slice_s, "warmup_steps": warmup_steps,
                       "order": "rotated by one case each round", "cpu_count": os.cpu_count()}
    out["case_specs"] = {n: {"factory": CASES[n].factory, "kwargs": CASES[n].kwargs, "tree": CASES[n].tree,
                             "description": CASES[n].description, "meta": workers[n].meta} for n in names}
    out["slices"] = [{n: dict(s, order=i) for i, (n, s) in enumerate(r.items())} for r in log]
    return out


def _f(v: float | None, fmt: str) -> str:
    return "-" if v is None else format(v, fmt)


def format_table(result: dict[str, Any]) -> str:
    """The summary as readable text: absolute figures, then the ratios with their spread."""
    cases = result["cases"]
    lines = [f"{'case':32s} {'sim s/s':>8s} {'steps/s':>8s} {'sim s/cpu s':>11s} {'iters/solve':>11s} "
             f"{'iters/step':>10s}  (medians of {next(iter(cases.values()))['slices'] if cases else 0} slices)"]
    for n, c in cases.items():
        lines.append(f"{n:32s} {_f(c['sim_s_per_wall_s']['median'], '8.2f')} "
                     f"{_f(c['env_steps_per_s']['median'], '8.0f')} {_f(c['sim_s_per_cpu_s']['median'], '11.2f')} "
                     f"{_f(c['newton_iters_per_solver_step'], '11.2f')} "
                     f"{_f(c['newton_iters_per_env_step'], '10.2f')}")
    for ref in result["references"]:
        lines.append("")
        lines.append(f"ratio to {ref} (per round; median [IQR q25-q75] (min-max)):")
        for n, c in cases.items():
            if ref not in c["ratios"]:
                continue
            for key, label in (("sim_s", "sim s/s"), ("env_steps", "steps/s"), ("sim_s_per_cpu_s", "sim s/cpu s")):
                q = c["ratios"][ref][key]
                lines.append(f"  {n:32s} {label:11s} {_f(q['median'], '7.3f')} [{_f(q['q25'], '.3f')}-"
                             f"{_f(q['q75'], '.3f')}] ({_f(q['min'], '.3f')}-{_f(q['max'], '.3f')})")
    return "\n".join(lines)
