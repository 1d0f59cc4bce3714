"""Output files and folders a command writes, checked before any work.

Each check refuses a name that cannot be written with a :class:`ModelError` naming the
option and what is wrong (an empty name, a directory where a file was asked for, a
missing or unwritable folder), so that a long run does not fail at its end.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .model.model import ModelError


#: what a training run writes in its folder (``train/ppo.py``, ``train/select_model.py``):
#: the files and folders ``--overwrite`` clears and that no output may be written over
RUN_ENTRIES = ("config.yaml", "model.zip", "vecnormalize.json", "vecnormalize.pkl", "learning_curve.png", "final_eval.json",
               "best_rollout.rrd", "eval", "best", "checkpoints", "monitor", "tensorboard", "selected")


def run_file_problem(p: Path) -> str | None:
    """Why ``p`` may not be an output: it is a file of a training run's own (an entry of
    :data:`RUN_ENTRIES` in a folder that holds a run, or inside one of its folders);
    None otherwise."""
    p = Path(os.path.abspath(p))
    for folder, entry in ((p.parent, p.name), (p.parent.parent, p.parent.name)):
        if entry in RUN_ENTRIES and ((folder / "config.yaml").is_file() or (folder / "checkpoints").is_dir()):
            return f"is a file of the training run in {_shown(str(folder))}; give a name outside the run's own files"
    return None


def _shown(path: str) -> str:
    """A path as a message shows it: cut to 200 characters."""
    return path if len(path) <= 200 else path[:200] + "..."


def check_output_file(path: str | None, option: str, stdout_ok: bool = False) -> None:
    """Refuse, before any work, an output file that cannot be written: an empty name,
    a directory, a missing or unwritable folder, a folder in which no file can be
    created (tried with a temporary file); ``-`` is standard output where ``stdout_ok``."""
    if path is None or (path == "-" and stdout_ok):
        return
    if path == "" or path == "-" or "\0" in path:
        raise ModelError(f"{option} {_shown(repr(path))}: give a file name"
                         + (", or - for standard output" if stdout_ok else ""))
    try:
        _check_output_file(Path(path), path, option)
    except OSError as exc:  # a name too long for the file system, say
        raise ModelError(f"{option} {_shown(path)}: cannot be a file name ({exc.strerror})") from None


def _check_output_file(p: Path, path: str, option: str) -> None:
    """:func:`check_output_file` for a path that is a file system name."""
    path = _shown(path)
    if p.is_dir():
        raise ModelError(f"{option} {path}: is a directory; give a file name")
    if p.exists() and not p.is_file():
        raise ModelError(f"{option} {path}: is not a regular file (a device, a pipe or a socket); give a file name")
    problem = run_file_problem(p)
    if problem:
        raise ModelError(f"{option} {path}: {problem}")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        if parent.exists():
            raise ModelError(f"{option} {path}: {parent} is not a folder")
        raise ModelError(f"{option} {path}: the folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ModelError(f"{option} {path}: the folder {parent} is not writable")
    if p.exists():
        if p.is_file() and not os.access(p, os.W_OK):
            raise ModelError(f"{option} {path}: the file is not writable")
        return  # a file, or a device or pipe the user named (written to as it is)
    try:
        with tempfile.NamedTemporaryFile(dir=parent, prefix=".amputee-gym-probe-"):
            pass
    except OSError as exc:
        raise ModelError(f"{option} {path}: cannot be written in {parent} ({exc.strerror})") from None


def folder_problem(folder: Path) -> str | None:
    """Why ``folder`` could not be made or used as a folder, or None: the folders it lacks
    are made and removed again, so that a refusal that comes later leaves nothing behind."""
    if folder.exists():
        return None if folder.is_dir() else "exists and is not a folder"
    made = []
    try:
        for q in reversed([q for q in (folder, *folder.parents) if not q.exists()]):
            q.mkdir()
            made.append(q)
    except OSError as exc:
        return f"cannot make {q} ({exc.strerror or type(exc).__name__})"
    finally:
        for q in reversed(made):
            q.rmdir()
    return None


def check_output_dir(path: str | None, option: str) -> None:
    """Create, before any work, an output folder, and refuse one that cannot be created
    or written."""
    if path is None:
        return
    if path == "" or "\0" in path:
        raise ModelError(f"{option} {_shown(repr(path))}: give a folder name")
    p = Path(path)
    try:
        exists, is_dir = p.exists(), p.is_dir()
    except OSError as exc:
        raise ModelError(f"{option} {_shown(path)}: cannot be a folder name ({exc.strerror})") from None
    path = _shown(path)
    if exists and not is_dir:
        raise ModelError(f"{option} {path}: exists and is not a directory")
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ModelError(f"{option} {path}: cannot be created ({exc.strerror})") from None
    if not os.access(p, os.W_OK):
        raise ModelError(f"{option} {path}: the folder is not writable")
