"""A run folder's files: atomic saves, checkpoints, the evaluation history and the
monitor logs kept whole across resumed processes, and the lock against a second trainer.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
import re
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

#: the monitor logs' columns beyond SB3's r, l, t: the env's distance walked and its step
#: count over the whole run (across resumed processes) at the episode's end
MONITOR_KEYS = ("distance_m", "run_steps")
#: a name for this run's temporary files, which start with it
TMP_PREFIX = ".tmp_"




# --------------------------------------------------------------------------- files

def atomic_file(path: Path, save: Callable[[Path], Any]) -> Path:
    """Write ``path`` through ``save(tmp)``: a temporary file in the same folder, synced,
    then renamed over ``path``; a kill at any point leaves the previous ``path``. The
    temporary name keeps ``path``'s suffix (SB3 and numpy add one where it is missing)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{TMP_PREFIX}{os.getpid()}_{path.name}")
    try:
        save(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path: Path, text: str) -> Path:
    """``path.write_text(text)``, atomically."""
    return atomic_file(path, lambda p: p.write_text(text))


def last_checkpoint(run_dir: Path) -> tuple[Path, Path | None, int] | None:
    """The run's latest checkpoint: (model, VecNormalize statistics or None, timesteps)."""
    ck = run_dir / "checkpoints"
    best = None
    for p in ck.glob("ppo_*_steps.zip"):
        m = re.search(r"^ppo_(\d+)_steps\.zip$", p.name)
        if m and (best is None or int(m.group(1)) > best[2]):
            vn = ck / p.name.replace("ppo_", "ppo_vecnormalize_").replace(".zip", ".json")
            best = (p, vn if vn.exists() else None, int(m.group(1)))
    return best


def atomic_save(model, venv, directory: Path, steps: int) -> Path:
    """Save ``ppo_<steps>_steps.zip`` and its VecNormalize statistics atomically: a
    kill during the write leaves the previous checkpoints as they were."""
    from .policy_files import save_statistics

    atomic_file(directory / f"ppo_vecnormalize_{steps}_steps.json", lambda p: save_statistics(venv, p))
    # the model last: its presence means the pair is complete
    return atomic_file(directory / f"ppo_{steps}_steps.zip", lambda p: model.save(str(p)))


def zip_problem(path: Path) -> str | None:
    """Why ``path`` is not a complete zip archive (a model file), or None where it is."""
    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
        return None if bad is None else f"its member {bad} is damaged"
    except zipfile.BadZipFile as e:
        return f"not a complete zip archive ({e})"
    except OSError as e:
        return f"cannot be read ({e.strerror})"


def run_dir_entries(out: Path) -> list[Path]:
    """What a run folder holds, apart from its lock file."""
    return [p for p in out.iterdir() if p.name != ".lock"] if out.is_dir() else []


def looks_like_run(out: Path) -> bool:
    """Whether a folder holds a training run (a config.yaml, checkpoints or monitor logs)."""
    return (out / "config.yaml").is_file() or (out / "checkpoints").is_dir() or (out / "monitor").is_dir()


def lock_run(out: Path):
    """An exclusive lock on the run folder for this process's lifetime (the open lock
    file, to keep); another training process on the same folder is refused."""
    try:
        import fcntl
    except ImportError:  # not on this platform: no lock
        return None
    f = open(out / ".lock", "a")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise SystemExit(f"{out}: another training process is writing this run; let it finish or stop it "
                         "first") from None
    return f


def clear_run_dir(out: Path) -> list[str]:
    """Remove what a run wrote in its folder (:data:`~amputee_gym.outputs.RUN_ENTRIES`
    and the temporary files of a killed process); returns the names of the other
    entries, which are kept."""
    from amputee_gym.outputs import RUN_ENTRIES

    kept = []
    for p in run_dir_entries(out):
        if p.name not in RUN_ENTRIES and not p.name.startswith(TMP_PREFIX):
            kept.append(p.name)
        elif p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
    return sorted(kept)


def remove_stale_tmp(out: Path) -> None:
    """Remove the temporary files that a killed process left in the run folder."""
    for folder in (out, out / "checkpoints", out / "best", out / "eval", out / "monitor"):
        if folder.is_dir():
            for p in folder.glob(f"{TMP_PREFIX}*"):
                p.unlink(missing_ok=True)


# --------------------------------------------------------------------------- history

def load_history(path: Path) -> dict[str, list]:
    """An evaluation history (``evaluations.npz``) as lists: timesteps, results (each
    evaluation's episode returns) and ep_lengths; empty where there is none."""
    if not Path(path).exists():
        return {"timesteps": [], "results": [], "ep_lengths": []}
    try:  # np.load refuses pickled arrays (allow_pickle is False)
        with np.load(path) as d:
            h = {"timesteps": [int(t) for t in d["timesteps"]],
                 "results": [list(map(float, r)) for r in d["results"]],
                 "ep_lengths": [list(map(int, n)) for n in d["ep_lengths"]]}
    except Exception as e:  # noqa: BLE001 - a file cut short, another layout, a pickle
        raise SystemExit(f"{path}: not an evaluation history of train/ppo.py ({type(e).__name__}: "
                         f"{(str(e).splitlines() or [''])[0][:120]}); move it aside to resume with a new one") from None
    if not len(h["timesteps"]) == len(h["results"]) == len(h["ep_lengths"]):
        raise SystemExit(f"{path}: not an evaluation history of train/ppo.py (its timesteps, results and episode "
                         "lengths differ in number); move it aside to resume with a new one")
    return h


def save_history(path: Path, history: dict[str, list]) -> None:
    """Write an evaluation history atomically, in the layout of SB3's EvalCallback."""
    def save(p: Path) -> None:
        with open(p, "wb") as f:
            np.savez(f, timesteps=np.asarray(history["timesteps"], dtype=np.int64),
                     results=np.asarray(history["results"], dtype=np.float64),
                     ep_lengths=np.asarray(history["ep_lengths"], dtype=np.int64))

    atomic_file(Path(path), save)


def _read_monitor(path: Path) -> tuple[str, list[str], list[list[str]]]:
    """A monitor log's header line, columns and complete rows (a row cut short by a kill
    is left out)."""
    text = path.read_text()
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    elif lines:
        lines.pop()  # no newline at its end: cut short while it was written
    if len(lines) < 2 or not lines[0].startswith("#"):
        raise ValueError("no '#{...}' header line and column line")
    rows = list(csv.reader(lines[2:]))
    return lines[0], next(csv.reader([lines[1]])), rows


def _csv_text(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def _row_steps(v: str) -> float:
    """A monitor row's ``run_steps``; infinite where it is unreadable (the row then goes
    with the superseded ones)."""
    try:
        return float(v)
    except ValueError:
        return math.inf


def rewind_history(out: Path, steps: int, n_envs: int) -> tuple[int, int]:
    """Before resuming from the checkpoint at ``steps`` timesteps: move the evaluations
    after it to ``eval/superseded.npz`` and the monitor episodes that end after it to
    ``monitor/env_K.superseded.csv`` (the resumed process trains those steps again).
    Returns (evaluations moved, episodes moved)."""
    ev_path = out / "eval" / "evaluations.npz"
    moved_ev = 0
    if ev_path.exists():
        h = load_history(ev_path)
        later = [i for i, t in enumerate(h["timesteps"]) if t > steps]
        if later:
            sup_path = out / "eval" / "superseded.npz"
            sup = load_history(sup_path)
            for key in sup:
                sup[key] += [h[key][i] for i in later]
                h[key] = [v for i, v in enumerate(h[key]) if i not in later]
            save_history(sup_path, sup)
            save_history(ev_path, h)
            moved_ev = len(later)
    moved_ep = 0
    env_steps = steps // n_envs
    for log in sorted((out / "monitor").glob("env_*.monitor.csv")):
        try:
            header, columns, rows = _read_monitor(log)
        except (OSError, ValueError):
            header, columns, rows = "", [], []
        if "run_steps" not in columns:
            # a log without the run's step counts cannot be cut at the checkpoint: kept aside whole
            os.replace(log, log.with_name(log.name.replace(".monitor.csv", ".earlier.monitor.csv")))
            continue
        k = columns.index("run_steps")
        keep: list[list[str]] = []
        drop: list[list[str]] = []
        for r in rows:
            (keep if len(r) == len(columns) and _row_steps(r[k]) <= env_steps else drop).append(r)
        if drop:
            sup_path = log.with_name(log.name.replace(".monitor.csv", ".superseded.csv"))
            old = sup_path.read_text() if sup_path.exists() else f"{header}\n{_csv_text([columns])}"
            write_text_atomic(sup_path, old + _csv_text(drop))
            moved_ep += len(drop)
        write_text_atomic(log, f"{header}\n{_csv_text([columns] + keep)}")
    return moved_ev, moved_ep


def best_so_far(out: Path) -> float:
    """The mean evaluation return (the mean over an evaluation's episodes, as SB3's
    EvalCallback compares) that a new best model must beat: the highest of the history,
    its superseded evaluations and the best model's own record; -inf without a best
    model."""
    if not (out / "best" / "best_model.zip").exists():
        return -math.inf
    means = [-math.inf]
    for name in ("evaluations.npz", "superseded.npz"):
        means += [float(np.mean(r)) for r in load_history(out / "eval" / name)["results"]]
    try:
        means.append(float(json.loads((out / "best" / "best.json").read_text())["mean_reward"]))
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return max(means)
