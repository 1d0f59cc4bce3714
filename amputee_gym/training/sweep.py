"""Seeds and sweeps of a training config on Ray Tune; each trial is one train/ppo.py run.

    python train/sweep.py --config CONFIG [--seeds K] [--set KEY=V1,V2 ...] [--out DIR]
    python train/sweep.py --config CONFIG --search optuna --trials N --set KEY=LO..HI[:log] ... [--metric M]
    python train/sweep.py ... --address HOST:PORT          # join a running Ray cluster

A grid is every combination of the ``--set`` values, each trained with ``--seeds K``
seeds (the config's seed, seed + 1, ...). KEY is a dotted field of the config schema
(train/run_config.py): ``env.slope_deg``, ``env.reward_weights.forward``,
``ppo.learning_rate``, ``ppo.policy_kwargs.log_std_init``, ``normalize.gamma``,
``eval.episodes``, ``n_envs``, ... (``env.ARG`` and ``eval_env.ARG`` an argument of
AmputeeWalkEnv). Values are YAML, split at the commas outside brackets:
``ppo.policy_kwargs.net_arch=[64,64],[128,128]``; ``3e-4`` reads as a number.

``--search optuna --trials N`` draws N trials with Optuna's sampler (through Ray Tune's
OptunaSearch) instead: each ``--set`` key takes one of its values, or a value in its
range ``LO..HI`` (uniform; log-uniform with ``:log``; integers where both ends are), and
the search steers toward ``--metric`` of the trial's final evaluation (default
``distance_m_mean``, maximised; ``fall_rate`` and ``cot_mech_mean`` are minimised). Each
trial trains one seed, the config's.

Each trial is ``python train/ppo.py`` on its own config (``SWEEP/configs/TRIAL.yaml``)
into ``SWEEP/TRIAL/``, the layout of a single run, its output appended to
``SWEEP/logs/TRIAL.log``. Ray reserves it one CPU per worker process of its vector env
(ceil(n_envs / envs_per_worker); one for n_envs = 1, which steps in the trainer), so
that trials do not oversubscribe a node. A trial with ``pin_workers`` first claims that
many CPUs of its node (a lock file per CPU) and runs on them, so that concurrent trials
do not pin their workers to the same CPUs.

Run the same command again to continue an interrupted sweep: finished trials (those
with ``final_eval.json``) are left alone and only report their result again, unfinished
ones resume from their last checkpoint (``train/ppo.py --resume``), with their history.
Ray Tune's own state is in ``SWEEP/tune/``. ``python train/evaluate.py SWEEP``
evaluates every trial on the same seeds and aggregates them per grid point.

Without ``--address`` a local Ray starts with this machine's CPUs (or ``--num-cpus``),
every process bound to 127.0.0.1, no dashboard and no usage statistics. With
``--address HOST:PORT`` the driver joins a running cluster (README, "Seeds and sweeps on Ray").
"""

from __future__ import annotations

import argparse
import copy
import itertools
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("AMPUTEE_GYM_QUIET", "1")
#: the trainer each trial runs as a script, ``python .../amputee_gym/training/ppo.py ARGS``
PPO_SCRIPT = Path(__file__).resolve().parent / "ppo.py"

import yaml

from amputee_gym.training.run_config import (
    CHECKPOINT_FIELDS,
    EVAL_FIELDS,
    NORMALIZE_FIELDS,
    POLICY_KWARGS,
    PPO_FIELDS,
    ConfigError,
    check_config,
    load_config,
    plain_config,
)

from amputee_gym.training.aggregate import read_sweep_file
from amputee_gym.outputs import folder_problem
from amputee_gym.model.loader import load_yaml_text
from amputee_gym.model.model import short_repr

#: the mappings of a config whose fields ``--set`` may name, with their checks
SECTION_FIELDS = {"ppo": PPO_FIELDS, "normalize": NORMALIZE_FIELDS, "eval": EVAL_FIELDS,
                  "checkpoint": CHECKPOINT_FIELDS}
#: the config's top-level fields that ``--set`` may name
TOP_FIELDS = ("max_episode_steps", "n_envs", "total_timesteps", "envs_per_worker", "pin_workers", "batch_threads",
              "decision", "controller")
#: the final evaluation's metrics a search may steer toward, and which way
METRICS = {"distance_m_mean": "max", "steps_mean": "max", "speed_m_s_mean": "max", "fall_rate": "min",
           "cot_mech_mean": "min"}
#: the sweep's definition in its folder
SWEEP_FILE = "sweep.json"
#: the most trials a sweep runs (grid points × seeds)
MAX_TRIALS = 10_000
#: the fields of sweep.json that do not define the sweep (a restart may change them): the
#: command and the config's path, whose content is in ``base``
NOT_DEFINING = ("command", "config")
_RANGE = re.compile(r"^(?P<lo>[^,\[\]{}]+?)\.\.(?P<hi>[^,\[\]{}:]+?)(?::(?P<log>log))?$")
_INT_EXP = re.compile(r"^[+-]?\d+[eE]\+?\d+$")


# --------------------------------------------------------------------------- --set

def split_values(text: str) -> list[str]:
    """``text`` split at the commas outside brackets and quotes."""
    parts: list[str] = []
    cur: list[str] = []
    depth, quote = 0, None
    for ch in text:
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{(":
            depth += 1
        elif ch in "]})":
            depth -= 1
        elif ch == "," and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            continue
        cur.append(ch)
    parts.append("".join(cur).strip())
    return parts


def parse_value(text: str) -> Any:
    """A ``--set`` value as YAML reads it, except that numbers in exponent notation
    (``3e-4``, ``1e5``), which PyYAML reads as text, are numbers (``1e5`` an integer)."""
    from amputee_gym.model.model import ModelError

    try:  # the model files' limits: nesting, nodes with aliases expanded, no repeated key
        v = load_yaml_text(text, "the value", "a --set value")
    except ModelError as e:
        raise ValueError(f"{short_repr(text)} is not a YAML value ({str(e).removeprefix('the value: ')})") from None
    if isinstance(v, str):
        try:
            x = float(v)
        except ValueError:
            return v
        if not math.isfinite(x):
            return v
        return int(x) if _INT_EXP.match(v.strip()) and x.is_integer() else x
    return v


def parse_set(item: str) -> tuple[str, dict]:
    """``KEY=V1,V2,...`` as (key, ``{"values": [...]}``), or ``KEY=LO..HI[:log]`` as
    (key, ``{"range": [lo, hi], "log": bool, "integer": bool}``)."""
    key, eq, rhs = item.partition("=")
    key = key.strip()
    if not eq or not key or not rhs.strip():
        raise SystemExit(f"--set {item!r}: give KEY=V1,V2,... (e.g. ppo.learning_rate=1.0e-4,3.0e-4), or for "
                         "--search a range KEY=LO..HI or KEY=LO..HI:log")
    m = _RANGE.match(rhs.strip())
    if m:
        try:
            lo, hi = parse_value(m["lo"]), parse_value(m["hi"])
        except ValueError as e:
            raise SystemExit(f"--set {item!r}: {e}") from None
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (lo, hi)) or not lo < hi:
            raise SystemExit(f"--set {item!r}: a range LO..HI takes two numbers with LO < HI")
        if m["log"] and lo <= 0:
            raise SystemExit(f"--set {item!r}: a log range needs LO > 0")
        return key, {"range": [lo, hi], "log": bool(m["log"]),
                     "integer": isinstance(lo, int) and isinstance(hi, int)}
    values = []
    for text in split_values(rhs):
        if not text:
            raise SystemExit(f"--set {item!r}: an empty value; give KEY=V1,V2,... without empty entries")
        try:
            values.append(parse_value(text))
        except ValueError as e:
            raise SystemExit(f"--set {item!r}: {e}") from None
    dup = [v for i, v in enumerate(values) if v in values[:i]]
    if dup:
        raise SystemExit(f"--set {item!r}: the value {dup[0]!r} is given twice")
    return key, {"values": values}


def env_arguments(env_id: str = "AmputeeWalk-v1") -> list[str]:
    """The arguments of the env ``env_id`` (the fields of a config's ``env``)."""
    from amputee_gym.env.config import arguments

    return list(arguments(env_id))


def check_key(key: str, env_id: str = "AmputeeWalk-v1") -> None:
    """Check that ``key`` names a field of the config schema that a sweep may vary, the
    ``env`` fields those of ``env_id``; a SystemExit names the key and what would be valid."""
    parts = key.split(".")
    head, rest = parts[0], parts[1:]
    where = f"--set {key}"
    if head == "seed" and not rest:
        raise SystemExit(f"{where}: the seeds are the sweep's: give --seeds K (seed, seed + 1, ... of the config)")
    if head == "name" and not rest:
        raise SystemExit(f"{where}: the sweep names its trials; give --out for the sweep's folder")
    if head in TOP_FIELDS:
        if rest:
            raise SystemExit(f"{where}: {head} is a single value, not a mapping; write --set {head}=V1,V2")
        return
    if head in SECTION_FIELDS:
        fields = SECTION_FIELDS[head]
        if len(rest) == 1 and rest[0] in fields:
            return
        if head == "ppo" and len(rest) == 2 and rest[0] == "policy_kwargs":
            if rest[1] in POLICY_KWARGS:
                return
            raise SystemExit(f"{where}: ppo.policy_kwargs has no field {rest[1]!r}; valid: {', '.join(POLICY_KWARGS)}")
        if head == "ppo" and rest == ["policy_kwargs"]:
            raise SystemExit(f"{where}: set one policy argument, e.g. ppo.policy_kwargs.net_arch; valid: "
                             f"{', '.join(POLICY_KWARGS)}")
        field = rest[0] if rest else ""
        raise SystemExit(f"{where}: {head} has no field {field!r}; valid: {', '.join(f'{head}.{k}' for k in fields)}")
    if head in ("env", "eval_env"):
        from amputee_gym.env.config import mapping_arguments

        args, mappings = env_arguments(env_id), mapping_arguments(env_id)
        if not rest or rest[0] not in args:
            raise SystemExit(f"{where}: {head}.{rest[0] if rest else ''} is not an argument of {env_id}; "
                             f"valid: {', '.join(args)}")
        if len(rest) == 1 or (len(rest) == 2 and rest[0] in mappings):
            return
        raise SystemExit(f"{where}: only {', '.join(mappings)} are mappings among {env_id}'s arguments; write "
                         f"{head}.ARG or {head}.{mappings[0]}.KEY")
    raise SystemExit(f"{where}: not a config field; valid: env.ARG, eval_env.ARG, ppo.FIELD, "
                     f"ppo.policy_kwargs.FIELD, normalize.FIELD, eval.FIELD, checkpoint.FIELD, {', '.join(TOP_FIELDS)}")


def set_dotted(cfg: dict, key: str, value: Any) -> None:
    """Set the dotted field ``key`` of ``cfg`` to ``value``, creating the mappings on the way."""
    parts = key.split(".")
    d = cfg
    for i, p in enumerate(parts[:-1]):
        if d.get(p) is None:
            d[p] = {}
        if not isinstance(d[p], dict):
            raise SystemExit(f"--set {key}: the config's {'.'.join(parts[:i + 1])} = {d[p]!r} is not a mapping")
        d = d[p]
    d[parts[-1]] = value


def trial_config(base: dict, overrides: dict, seed: int, name: str, where: str) -> dict:
    """The checked config of one trial: ``base`` with the dotted ``overrides``, the seed
    and the trial's name; a SystemExit starting with ``where`` names a value at fault."""
    cfg = copy.deepcopy(plain_config(base))
    for key, value in overrides.items():
        set_dotted(cfg, key, value)
    cfg["seed"], cfg["name"] = int(seed), name
    try:
        return check_config(cfg)
    except ConfigError as e:
        raise SystemExit(f"{where}: {e}") from None


def trial_cpus(cfg: dict) -> int:
    """The CPUs a trial reserves: one per worker process of its vector env
    (ceil(n_envs / envs_per_worker)); one for a single env, which steps in the trainer;
    ``batch_threads`` for a BatchedVecEnv, whose C threads step in the trainer."""
    if cfg.get("batch_threads"):  # a batched call runs no more threads than it has envs
        return min(int(cfg["batch_threads"]), int(cfg["n_envs"]))
    n = int(cfg["n_envs"])
    return 1 if n == 1 else math.ceil(n / int(cfg.get("envs_per_worker", 1)))


def describe(overrides: dict) -> str:
    """A grid point's overrides as ``key=value`` text (``base config`` for none)."""
    return ", ".join(f"{k}={json.dumps(v)}" for k, v in overrides.items()) or "base config"


# --------------------------------------------------------------------------- the sweep's definition

def sweep_definition(args: argparse.Namespace, cfg: dict, sets: list[tuple[str, dict]]) -> dict:
    """The sweep's definition (sweep.json): the base config, the seeds, the ``--set``
    axes, and for a grid its points and trials; every trial config checked here."""
    from amputee_gym.training.ppo import check_envs

    base_seed = int(cfg["seed"])
    seeds = [base_seed + i for i in range(args.seeds)]
    d: dict[str, Any] = {"config": str(args.config), "base": plain_config(cfg), "seeds": seeds,
                         "set": dict(sets), "mode": args.search or "grid",
                         "command": [Path(sys.argv[0]).name, *sys.argv[1:]]}
    checked_envs: list[dict] = []

    def check(overrides: dict, where: str) -> dict:
        c = trial_config(cfg, overrides, base_seed, "check", where)
        envs = {"env": c["env"], "eval_env": c["eval_env"]}
        if envs not in checked_envs:  # each distinct env once: building one takes a moment
            check_envs(c, where)
            checked_envs.append(envs)
        return c

    if args.search:
        for key, spec in sets:
            for v in spec.get("values", spec.get("range", [])):
                if isinstance(v, (list, dict)):
                    raise SystemExit(f"--set {key}: Optuna chooses among numbers, text, true/false and null; a "
                                     f"list such as {v!r} goes in a grid (leave out --search)")
                check({key: v}, f"--set {key}={json.dumps(v)}")
        d["search"] = {"trials": args.trials, "metric": args.metric, "mode": METRICS[args.metric]}
        return d
    ranges = [k for k, spec in sets if "range" in spec]
    if ranges:
        raise SystemExit(f"--set {ranges[0]}: a range LO..HI is for --search optuna; a grid takes a list of values "
                         "V1,V2,...")
    keys = [k for k, _ in sets]
    n_points = math.prod(len(spec["values"]) for _, spec in sets)
    if n_points * args.seeds > MAX_TRIALS:
        raise SystemExit(f"--set: {n_points} grid point(s) × --seeds {args.seeds} make {n_points * args.seeds} trials; "
                         f"a sweep has at most {MAX_TRIALS}")
    points = [dict(zip(keys, combo)) for combo in itertools.product(*(spec["values"] for _, spec in sets))]
    d["points"], d["trials"] = [], []
    for i, over in enumerate(points):
        c = check(over, f"--set {describe(over)}")
        d["points"].append({"index": i, "set": over, "label": describe(over)})
        for s in seeds:
            d["trials"].append({"name": f"p{i}_seed{s}", "point": i, "seed": s, "set": over, "cpus": trial_cpus(c)})
    return d


def prepare_folder(out: Path, definition: dict, cfg: dict) -> None:
    """Create the sweep folder with its sweep.json and trial configs, or check that an
    existing one holds this same sweep (to continue it)."""
    from amputee_gym.training.run_folder import write_text_atomic

    path = out / SWEEP_FILE
    if path.is_file():
        old = read_sweep_file(path)
        new = json.loads(json.dumps(definition))
        differ = sorted(k for k in set(old) | set(new) if k not in NOT_DEFINING and old.get(k) != new.get(k))
        if differ:
            raise SystemExit(f"{out}: holds another sweep (its {SWEEP_FILE} differs in {', '.join(differ)}); continue "
                             f"it with its own command ({' '.join(old.get('command', []))}), or give another --out")
    elif out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise SystemExit(f"{out}: exists and is not a sweep folder (no {SWEEP_FILE}); give another --out")
    out.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, json.dumps(definition, indent=2))
    for t in definition.get("trials", []):
        write_trial_config(out, trial_config(cfg, t["set"], t["seed"], t["name"], t["name"]))


def write_trial_config(out: Path, cfg: dict) -> Path:
    """Write a trial's config to ``SWEEP/configs/NAME.yaml`` (unless it is there already)."""
    from amputee_gym.training.run_folder import write_text_atomic

    path = out / "configs" / f"{cfg['name']}.yaml"
    text = yaml.safe_dump(plain_config(cfg), sort_keys=False)
    if not path.is_file() or path.read_text() != text:
        write_text_atomic(path, text)
    return path


# --------------------------------------------------------------------------- one trial

#: the launcher of a trial's train/ppo.py: it is sent SIGTERM when the Ray worker that
#: started it ends (PR_SET_PDEATHSIG, kept across exec), runs on the CPUs given (if any),
#: then becomes ``python train/ppo.py ARGS``
_LAUNCH = """\
import ctypes, os, signal, sys
try:
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)
except (OSError, AttributeError):
    pass
if os.getppid() != int(sys.argv[1]):
    sys.exit(143)
if sys.argv[2]:
    os.sched_setaffinity(0, [int(c) for c in sys.argv[2].split(",")])
os.execv(sys.executable, [sys.executable] + sys.argv[3:])
"""


def claim_cpus(n: int) -> tuple[list[int], list]:
    """``n`` CPUs of this process's that no other trial on this node holds: an
    exclusive lock on a file per CPU in a private folder, held while the returned
    files stay open; ``([], [])`` where fewer than ``n`` are free."""
    import fcntl
    import stat
    import tempfile

    folder = Path(tempfile.gettempdir()) / f"amputee_gym_cpus_{os.getuid()}"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        st = os.lstat(folder)
    except OSError:
        return [], []
    if not stat.S_ISDIR(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o077:
        return [], []  # not a folder of this user's alone: no claims
    got: list[int] = []
    files: list = []
    for cpu in sorted(os.sched_getaffinity(0)):
        f = open(folder / f"cpu{cpu}.lock", "a")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        got.append(cpu)
        files.append(f)
        if len(got) == n:
            return got, files
    for f in files:
        f.close()
    return [], []


def trial_finished(run: Path) -> bool:
    """Whether a trial's run is complete: its model and its final evaluation written."""
    return (run / "final_eval.json").is_file() and (run / "model.zip").is_file()


def trial_metrics(result: dict) -> dict:
    """What a finished trial reports to Tune: its final evaluation's summary and its
    training's size and time."""
    m = {k: v for k, v in result["summary"].items() if isinstance(v, (int, float))}
    m.update({f"training_{k}": v for k, v in result.get("training", {}).items()})
    return m


def run_trial(config: dict, sweep_dir: str, cwd: str) -> None:
    """One trial: train/ppo.py on the trial's config into ``SWEEP/TRIAL`` (resumed from
    its last checkpoint where it stopped; a finished run only reports again), its
    evaluations reported to Tune as they come and its final evaluation at the end."""
    from ray import tune
    from amputee_gym.training.run_folder import last_checkpoint, load_history, looks_like_run, write_text_atomic

    sweep = Path(sweep_dir)
    definition = json.loads((sweep / SWEEP_FILE).read_text())
    if "trial" in config:
        spec = next(t for t in definition["trials"] if t["name"] == config["trial"])
        report_progress = True
    else:  # a search: the trial's config is made here, from the values the searcher drew
        trial_id = tune.get_context().get_trial_id()
        spec = {"name": f"trial_{trial_id}", "point": None, "seed": definition["seeds"][0], "set": config["set"]}
        cfg = trial_config(definition["base"], spec["set"], spec["seed"], spec["name"], spec["name"])
        spec["cpus"] = trial_cpus(cfg)
        write_trial_config(sweep, cfg)
        meta = sweep / "trials" / f"{spec['name']}.json"
        if not meta.is_file():
            write_text_atomic(meta, json.dumps(spec, indent=2))
        report_progress = False  # Optuna takes only results with its metric in them
    name = spec["name"]
    run = sweep / name
    cfg_path = sweep / "configs" / f"{name}.yaml"
    log = sweep / "logs" / f"{name}.log"
    if not trial_finished(run):
        if last_checkpoint(run) is not None:
            args = ["--resume", str(run), "--config", str(cfg_path)]
        else:
            args = ["--config", str(cfg_path), "--out", str(run)] + (["--overwrite"] if looks_like_run(run) else [])
        cfg = yaml.safe_load(cfg_path.read_text())
        cpus, claims = claim_cpus(int(spec["cpus"])) if cfg.get("pin_workers") else ([], [])
        log.parent.mkdir(parents=True, exist_ok=True)
        evaluations = run / "eval" / "evaluations.npz"
        seen = None
        try:
            with open(log, "a") as f:
                f.write(f"=== {time.strftime('%Y-%m-%d %H:%M:%S')} train/ppo.py {' '.join(args)}"
                        + (f" on CPUs {cpus}" if cpus else "") + "\n")
                f.flush()
                proc = subprocess.Popen([sys.executable, "-c", _LAUNCH, str(os.getpid()), ",".join(map(str, cpus)),
                                         str(PPO_SCRIPT), *args, "--no-progress"],
                                        stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, cwd=cwd,
                                        env={**os.environ, "PYTHONUNBUFFERED": "1"})
                try:
                    while proc.poll() is None:
                        time.sleep(2.0)
                        if report_progress and evaluations.is_file() and evaluations.stat().st_mtime != seen:
                            seen = evaluations.stat().st_mtime
                            h = load_history(evaluations)
                            if h["timesteps"]:
                                r = h["results"][-1]
                                tune.report({"timesteps": h["timesteps"][-1], "eval_return_mean": sum(r) / len(r)})
                finally:
                    if proc.poll() is None:  # this trial is being stopped: the run keeps its last checkpoint
                        proc.terminate()
                        proc.wait()
        finally:
            for c in claims:
                c.close()
        if proc.returncode != 0 or not trial_finished(run):
            raise RuntimeError(f"trial {name}: train/ppo.py exited with status {proc.returncode}; its output is in "
                               f"{log}")
    tune.report(trial_metrics(json.loads((run / "final_eval.json").read_text())))


# --------------------------------------------------------------------------- Ray

def address_host(address: str) -> str:
    """The host of a Ray address ``HOST:PORT`` (``ray://HOST:PORT`` too)."""
    a = address.split("://", 1)[-1]
    if a.startswith("["):
        return a[1:a.find("]")]
    return a.rsplit(":", 1)[0] if a.count(":") == 1 else a


def is_loopback(host: str) -> bool:
    """Whether ``host`` is this machine's loopback address."""
    import ipaddress

    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


#: how long [s] the driver waits for the Ray cluster at ``--address`` to answer on its port
#: before it stops (Ray itself retries for minutes)
ADDRESS_TIMEOUT_S = 10.0
#: a local Ray's ``--num-cpus`` is at most this many per core of the machine
MAX_LOCAL_CPUS_PER_CORE = 4


def split_address(address: str) -> tuple[str, int]:
    """The (host, port) of a Ray address ``HOST:PORT`` or ``ray://HOST:PORT`` (an IPv6
    host in brackets); a malformed one ends the program naming the form."""
    form = "give HOST:PORT (or ray://HOST:PORT) with a port in [1, 65535]"
    scheme, sep, rest = address.rpartition("://")
    if sep and scheme != "ray":
        raise SystemExit(f"--address {address!r}: the scheme {scheme!r} is not Ray's; {form}")
    host, colon, port = rest.rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    if not colon or not host or not port.isdigit() or not 1 <= int(port) <= 65535 or len(address) > 300 \
            or any(c.isspace() or c in "/\\@?#" for c in host):
        raise SystemExit(f"--address {address!r}: {form}")
    return host, int(port)


#: the client's opening of an HTTP/2 connection (RFC 9113 §3.4): the preface, then an empty
#: SETTINGS frame; a gRPC server, as Ray's GCS and Ray Client servers are, answers with a
#: SETTINGS frame of its own
_HTTP2_OPENING = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])


def check_reachable(address: str, timeout_s: float = ADDRESS_TIMEOUT_S) -> None:
    """End the program, naming ``address``, unless its port answers within ``timeout_s``
    [s] as a gRPC server does (Ray waits minutes on a port that is silent)."""
    import socket

    host, port = split_address(address)
    hint = (f"start one there (ray start --head --port {port}), or leave --address out for a local Ray")
    try:
        conn = socket.create_connection((host, port), timeout=timeout_s)
    except OSError as exc:
        why = "no answer" if isinstance(exc, TimeoutError) else (exc.strerror or type(exc).__name__)
        raise SystemExit(f"--address {address}: no Ray cluster answers at {host}:{port} ({why}, after at most "
                         f"{timeout_s:g} s); {hint}") from None
    head = b""
    with conn:
        try:
            conn.sendall(_HTTP2_OPENING)
            while len(head) < 9:
                part = conn.recv(9 - len(head))
                if not part:
                    break
                head += part
        except OSError:
            pass
    if len(head) < 9 or head[3] != 4:
        raise SystemExit(f"--address {address}: the port answers, but not as a Ray cluster's does (no HTTP/2 "
                         f"settings within {timeout_s:g} s); {hint}")


def check_ray_arguments(args: argparse.Namespace) -> None:
    """Refuse a malformed ``--address`` or ``--node-ip-address``, and a ``--ray-temp-dir``
    that is not a folder this user can write, before any trial is prepared."""
    import ipaddress

    if args.address is not None:
        split_address(args.address)
    if args.node_ip_address is not None:
        try:
            ipaddress.ip_address(args.node_ip_address)
        except ValueError:
            raise SystemExit(f"--node-ip-address {args.node_ip_address!r}: not an IP address; give this machine's "
                             "address on the cluster's network, e.g. 10.0.0.5") from None
    if args.ray_temp_dir is not None:
        problem = folder_problem(Path(args.ray_temp_dir))
        if problem:
            raise SystemExit(f"--ray-temp-dir {args.ray_temp_dir}: {problem}; give a folder this user can write")


def start_ray(args: argparse.Namespace) -> None:
    """``ray.init``: a local Ray on 127.0.0.1 with this machine's CPUs, or the cluster
    at ``--address``; no dashboard, no usage statistics."""
    loopback = args.address is None or is_loopback(address_host(args.address))
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    if loopback:
        # on Linux Ray replaces a node address of 127.0.0.1 by the address of the interface
        # toward the default route (ray._private.services.resolve_ip_for_localhost), and its
        # servers then listen there; with this variable 0 it keeps 127.0.0.1
        os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"
    import ray

    env_vars = {"AMPUTEE_GYM_QUIET": "1"}
    if os.environ.get("PYTHONPATH"):
        env_vars["PYTHONPATH"] = os.environ["PYTHONPATH"]
    runtime_env = {"env_vars": env_vars}
    kw: dict[str, Any] = {"runtime_env": runtime_env, "logging_level": "WARNING", "log_to_driver": True}
    if args.address is None:
        ray.init(address="local", num_cpus=args.num_cpus or len(os.sched_getaffinity(0)), include_dashboard=False,
                 _node_ip_address="127.0.0.1", _temp_dir=args.ray_temp_dir, **kw)
    else:
        node_ip = "127.0.0.1" if loopback else args.node_ip_address
        try:
            ray.init(address=args.address, **({"_node_ip_address": node_ip} if node_ip else {}), **kw)
        except ConnectionError as exc:
            raise SystemExit(f"--address {args.address}: its port answers, but not as a Ray cluster ({exc}); give "
                             "the address that `ray start --head` printed") from None


def check_capacity(definition: dict, cfg: dict) -> None:
    """Refuse a sweep with a trial that needs more CPUs than the largest node has."""
    import ray

    nodes = [n.get("Resources", {}).get("CPU", 0.0) for n in ray.nodes() if n.get("Alive")]
    largest = max(nodes, default=0.0)
    needs = [(t["name"], t["cpus"]) for t in definition.get("trials", [])] or [("every trial", trial_cpus(cfg))]
    name, cpus = max(needs, key=lambda t: t[1])
    if cpus > largest:
        raise SystemExit(f"{name} needs {cpus} CPUs (one per worker process of its vector env, n_envs / "
                         f"envs_per_worker, or its batch_threads), and the largest node of this Ray has {largest:g}; "
                         "give --num-cpus, or fewer worker processes (envs_per_worker) or batch_threads, or a "
                         "cluster with larger nodes")


def check_private(folder: Path) -> None:
    """Refuse Ray Tune's state in ``folder`` unless every entry is this user's own and
    writable by no one else, and none is a link: restoring it unpickles it, which runs
    code."""
    import stat

    for p in [folder, *folder.rglob("*")]:
        st = os.lstat(p)
        if stat.S_ISLNK(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
            why = "a link" if stat.S_ISLNK(st.st_mode) else ("another user's" if st.st_uid != os.getuid()
                                                               else "writable by others")
            raise SystemExit(f"{p}: {why}; Ray Tune's state is restored by unpickling it, which runs code, so this "
                             f"sweep is not continued; remove {folder} to start its trials' Tune records afresh (the "
                             "run folders stay and resume), or give another --out")


def run_sweep(args: argparse.Namespace, out: Path, definition: dict, cfg: dict):
    """Run (or continue) the sweep on Ray Tune; returns Tune's ResultGrid."""
    from ray import tune
    from ray.tune import PlacementGroupFactory

    base = definition["base"]

    cpus = {t["name"]: t["cpus"] for t in definition.get("trials", [])}

    def resources(config: dict) -> PlacementGroupFactory:
        if "trial" in config:
            return PlacementGroupFactory([{"CPU": cpus[config["trial"]]}])
        merged = copy.deepcopy(base)
        for k, v in config["set"].items():
            set_dotted(merged, k, v)
        return PlacementGroupFactory([{"CPU": trial_cpus(merged)}])

    def trial_name(trial) -> str:
        return trial.config["trial"] if "trial" in trial.config else f"trial_{trial.trial_id}"

    trainable = tune.with_resources(tune.with_parameters(run_trial, sweep_dir=str(out), cwd=os.getcwd()),
                                    resources)
    if definition["mode"] == "grid":
        param_space: dict = {"trial": tune.grid_search([t["name"] for t in definition["trials"]])}
        tune_config = tune.TuneConfig(trial_name_creator=trial_name, trial_dirname_creator=trial_name)
    else:
        from ray.tune.search.optuna import OptunaSearch

        space = {}
        for key, spec in definition["set"].items():
            if "values" in spec:
                space[key] = tune.choice(spec["values"])
            else:
                lo, hi = spec["range"]
                if spec["integer"]:
                    space[key] = (tune.lograndint if spec["log"] else tune.randint)(lo, hi + 1)
                else:
                    space[key] = (tune.loguniform if spec["log"] else tune.uniform)(lo, hi)
        param_space = {"set": space}
        search = definition["search"]
        tune_config = tune.TuneConfig(search_alg=OptunaSearch(seed=int(cfg["seed"])), metric=search["metric"],
                                      mode=search["mode"], num_samples=search["trials"],
                                      trial_name_creator=trial_name, trial_dirname_creator=trial_name)
    steps = int(base["total_timesteps"])
    per_trial = [int(t["set"].get("total_timesteps", steps)) for t in definition.get("trials", [])]
    total_steps = sum(per_trial) or steps * int(definition.get("search", {}).get("trials", 1))
    tune_dir = out / "tune"
    if tune.Tuner.can_restore(str(tune_dir)):
        check_private(tune_dir)
        print(f"continuing the sweep in {out}: finished trials stay as they are, unfinished ones resume", flush=True)
        tuner = tune.Tuner.restore(str(tune_dir), trainable=trainable, resume_unfinished=True, resume_errored=True,
                                   param_space=param_space)
    else:
        tuner = tune.Tuner(trainable, param_space=param_space, tune_config=tune_config,
                           run_config=tune.RunConfig(name="tune", storage_path=str(out),
                                                     failure_config=tune.FailureConfig(max_failures=0), verbose=1,
                                                     callbacks=[_sweep_progress(total_steps)]))
    return tuner.fit()


def _sweep_progress(total_steps: int):
    """A Tune callback that draws the sweep's progress bar: the timesteps its trials have
    reported (each evaluation's), out of every trial's total, with the time left."""
    from ray import tune

    from amputee_gym.progress import progress_bar

    class SweepProgress(tune.Callback):
        def __init__(self) -> None:
            self.bar = progress_bar(total_steps, "sweep", unit="step")
            self.seen: dict[str, int] = {}

        def on_trial_result(self, iteration, trials, trial, result, **info) -> None:
            steps = result.get("timesteps")
            if isinstance(steps, (int, float)):
                last = self.seen.get(trial.trial_id, 0)
                self.bar.update(max(0, int(steps) - last))
                self.seen[trial.trial_id] = max(last, int(steps))

        def on_experiment_end(self, trials, **info) -> None:
            self.bar.close()

    return SweepProgress()


def trial_names(out: Path, definition: dict) -> list[str]:
    """The sweep's trials: a grid's from its definition, a search's as far as drawn."""
    if "trials" in definition:
        return [t["name"] for t in definition["trials"]]
    return sorted(p.stem for p in (out / "trials").glob("*.json"))


def main(argv: list[str] | None = None) -> int:
    """Run or continue a sweep; the exit status is 0 when every trial has finished."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", required=True, help="the training config every trial starts from")
    ap.add_argument("--seeds", type=int, default=1, help="seeds per grid point: the config's seed, seed + 1, ...")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2",
                    help="a grid axis (or a search's choice or range LO..HI[:log]) over a dotted config field")
    ap.add_argument("--search", choices=("optuna",), default=None, help="search with Optuna instead of a grid")
    ap.add_argument("--trials", type=int, default=None, help="trials of a search")
    ap.add_argument("--metric", choices=tuple(METRICS), default="distance_m_mean",
                    help="the final evaluation's metric a search steers toward (default distance_m_mean)")
    ap.add_argument("--total-timesteps", type=int, default=None, help="every trial's timesteps (default: the config's)")
    ap.add_argument("--out", default=None, help="the sweep's folder (default runs/NAME_sweep)")
    ap.add_argument("--address", default=None, help="join the Ray cluster at HOST:PORT instead of starting a local Ray")
    ap.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (default: this machine's)")
    ap.add_argument("--ray-temp-dir", default=None, help="the local Ray's temporary folder (default: Ray's own)")
    ap.add_argument("--node-ip-address", default=None,
                    help="with --address of another machine: this machine's address in the cluster (default: Ray's "
                         "guess)")
    args = ap.parse_args(argv)
    if not 1 <= args.seeds <= MAX_TRIALS:
        raise SystemExit(f"--seeds {args.seeds}: give a number of seeds in [1, {MAX_TRIALS}]")
    if args.search and (args.trials is None or args.trials < 1):
        raise SystemExit("--search optuna needs --trials N (N >= 1), the number of trials to draw")
    if args.trials is not None and not args.search:
        raise SystemExit("--trials is the size of a search; give --search optuna, or leave --trials out for a grid")
    if args.search and args.seeds != 1:
        raise SystemExit("--search optuna trains one seed per trial; leave out --seeds, then run the chosen setting "
                         "with --seeds K as a grid")
    if args.search and not args.set:
        raise SystemExit("--search optuna needs at least one --set KEY=V1,V2 or KEY=LO..HI to search over")
    if args.address is not None and (args.num_cpus is not None or args.ray_temp_dir is not None):
        raise SystemExit("--num-cpus and --ray-temp-dir size a local Ray; a cluster at --address has its own")
    if args.num_cpus is not None and not 1 <= args.num_cpus <= MAX_LOCAL_CPUS_PER_CORE * os.cpu_count():
        raise SystemExit(f"--num-cpus {args.num_cpus}: give at least one CPU, and at most "
                         f"{MAX_LOCAL_CPUS_PER_CORE * os.cpu_count()} ({MAX_LOCAL_CPUS_PER_CORE} per core of this "
                         f"machine's {os.cpu_count()}); a local Ray runs every trial here")
    check_ray_arguments(args)
    if args.total_timesteps is not None and args.total_timesteps < 1:
        raise SystemExit(f"--total-timesteps {args.total_timesteps}: give a number of timesteps >= 1")
    cfg = load_config(args.config)
    if args.total_timesteps is not None:
        cfg["total_timesteps"] = args.total_timesteps
    sets = [parse_set(s) for s in args.set]
    keys = [k for k, _ in sets]
    for i, k in enumerate(keys):
        if k in keys[:i]:
            raise SystemExit(f"--set {k}: given twice; give its values once, KEY=V1,V2,...")
        check_key(k, cfg["env"].get("id", "AmputeeWalk-v1"))
    definition = sweep_definition(args, cfg, sets)
    out = Path(args.out or Path("runs") / f"{cfg['name']}_sweep").resolve()
    if args.address is not None:
        check_reachable(args.address)
    prepare_folder(out, definition, cfg)
    n = len(definition.get("trials", [])) or definition["search"]["trials"]
    print(f"sweep of {n} trial(s) in {out}", flush=True)

    start_ray(args)
    import ray

    try:
        check_capacity(definition, cfg)
        results = run_sweep(args, out, definition, cfg)
    finally:
        ray.shutdown()
    names = trial_names(out, definition)
    unfinished = [t for t in names if not trial_finished(out / t)]
    for r in results:
        if r.error is not None:
            print(f"error: {str(r.error).strip().splitlines()[-1]}", flush=True)
    done = len(names) - len(unfinished)
    print(f"{done} of {len(names)} trial(s) finished in {out}", flush=True)
    if unfinished or (args.search and len(names) < definition["search"]["trials"]):
        print(f"unfinished: {', '.join(unfinished) or 'trials not yet drawn'}; run the same command again to "
              "continue them", flush=True)
        return 1
    print(f"aggregate them with: python train/evaluate.py {out}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
