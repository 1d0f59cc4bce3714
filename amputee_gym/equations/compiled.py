"""Compiled equations: build once, cache on disk, call many times (PyDy's idea).

:func:`compile_model` returns a :class:`CompiledSystem`. The first call for a model
derives the equations with sympy, generates C, and compiles it; the result is kept
in the cache directory (``$AMPUTEE_GYM_CACHE``, default ``~/.cache/amputee_gym``)
under a key made of the model's equation hash, the formulation and
:data:`GENERATOR_VERSION`. A later call, in any process, only loads the ``.so``.
The hot path (:meth:`CompiledSystem.evaluate`) touches numpy arrays only.
"""

from __future__ import annotations

import ctypes
import fcntl
import functools
import hashlib
import json
import os
import shutil
import stat
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from ..model.model import Model
from ..model.functions import uses_terrain
from . import codegen
from .formulations import FORMULATIONS

GENERATOR_VERSION = "12"
STEP_SOURCE = Path(__file__).with_name("hht_step.c")
# read once at import, so that a process keeps building and keying the step its own
# ctypes signatures were written for, even if the file is edited while it runs
STEP_TEXT = (STEP_SOURCE.read_text() + "\n" + STEP_SOURCE.with_name("control_step.c").read_text() + "\n"
             + (Path(__file__).parents[1] / "muscle" / "muscle_step.c").read_text() + "\n"
             + (Path(__file__).parents[1] / "control" / "reflex_step.c").read_text())
TERRAIN_TEXT = STEP_SOURCE.with_name("terrain.c").read_text()


def cache_root() -> Path:
    """The equation cache directory: ``$AMPUTEE_GYM_CACHE``, else the platform's user
    cache (``$XDG_CACHE_HOME`` or ``~/.cache`` on Linux, ``~/Library/Caches`` on macOS,
    ``%LOCALAPPDATA%`` on Windows) under ``amputee_gym``."""
    root = os.environ.get("AMPUTEE_GYM_CACHE")
    if root:
        return Path(root)
    if sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    elif os.name == "nt":
        base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local"))
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "amputee_gym"


def element_code_hash(model: Model) -> str:
    """A hash of the code that writes the model's equations: the whole source of each
    module that defines one of its element classes (or their bases: the helpers they
    call live there too), and of the element functions, the derivation and the code
    generator. An edited element, built in or registered by a user, is never served from
    an old build; an element whose source cannot be read (a class made in a notebook)
    is keyed on its name, with a warning."""
    from ..model import elements, functions
    from . import symbolic

    modules = {c.__module__ for el in model.elements for c in type(el).__mro__ if c is not object}
    parts = [_source(m) for m in sorted(modules)]
    parts += [_source(mod.__name__) for mod in (elements, functions, symbolic, codegen)]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


@functools.lru_cache(maxsize=None)
def _source(module_name: str) -> str:
    """The source text of a module (read once), or its name where none is kept."""
    import inspect

    mod = sys.modules.get(module_name)
    try:
        return inspect.getsource(mod)
    except (OSError, TypeError):
        warnings.warn(f"amputee_gym: the source of module {module_name!r} cannot be read; its elements' "
                      "equations are cached under its name only, and an edit to them is not seen", RuntimeWarning,
                      stacklevel=3)
        return module_name


def cache_key(model: Model, formulation: str) -> str:
    blob = json.dumps({"model": model.equation_hash(), "formulation": formulation,
                       "generator": GENERATOR_VERSION, "cflags": codegen.CFLAGS,
                       "step": hashlib.sha256((TERRAIN_TEXT + STEP_TEXT).encode()).hexdigest(),
                       "elements": element_code_hash(model)}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def kernel_source_key(model: Model, formulation: str) -> str:
    """The key of a model's generated kernels alone (as :func:`cache_key`, without the
    compiled step's source): a change of the step recompiles, but derives nothing."""
    blob = json.dumps({"model": model.equation_hash(), "formulation": formulation,
                       "generator": GENERATOR_VERSION, "terrain": hashlib.sha256(TERRAIN_TEXT.encode()).hexdigest(),
                       "elements": element_code_hash(model)}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]


def _stderr_progress(name: str) -> Callable[[str], None]:
    t0 = time.perf_counter()

    def say(msg: str) -> None:
        if not os.environ.get("AMPUTEE_GYM_QUIET"):
            print(f"[amputee_gym] building {name}: {msg} ({time.perf_counter() - t0:.1f} s)", file=sys.stderr, flush=True)

    return say


@dataclass(frozen=True)
class AuxLayout:
    """Where the kernels' aux vector keeps its entries: absolute q [m, rad] and q̇
    (``nq`` each), then V [J], the dissipated, actuator and hydraulic powers [W],
    then the ``nu`` unilateral functions H and their rates Ḣ, then the ``extra``
    entries by name: the friction power ``P_fric`` [W] and each named actuator's
    power ``work:<name>`` [W] where the model has them, and the elements' outputs
    (``<element>.<key>``, :meth:`~amputee_gym.model.elements.Element.outputs`)."""

    nq: int
    nu: int
    extra: tuple[str, ...] = ()

    @property
    def size(self) -> int:
        return 2 * self.nq + 4 + 2 * self.nu + len(self.extra)

    @property
    def q(self) -> slice:
        return slice(0, self.nq)

    @property
    def qd(self) -> slice:
        return slice(self.nq, 2 * self.nq)

    @property
    def powers(self) -> slice:
        """V, P_diss, P_act, P_hyd."""
        return slice(2 * self.nq, 2 * self.nq + 4)

    @property
    def H(self) -> slice:
        return slice(2 * self.nq + 4, 2 * self.nq + 4 + self.nu)

    @property
    def Hd(self) -> slice:
        return slice(2 * self.nq + 4 + self.nu, 2 * self.nq + 4 + 2 * self.nu)

    @property
    def extras(self) -> slice:
        return slice(2 * self.nq + 4 + 2 * self.nu, self.size)

    def index(self, name: str) -> int:
        """The aux index of the extra entry ``name``."""
        try:
            return 2 * self.nq + 4 + 2 * self.nu + self.extra.index(name)
        except ValueError:
            raise KeyError(f"no kernel output {name!r}; outputs are {list(self.extra)}") from None


@dataclass(frozen=True)
class KernelSettings:
    """The settings vector of ``hht_step.c``'s ``hht_solve`` and ``hht_run``, by name:
    step ``h`` [s], HHT ``alpha``, Newton tolerances (as :class:`Settings`), the arming
    height of a released foot [m] (``hht_run`` only), simplified Newton (factors kept
    while the corrections contract), and, for ``hht_run``, whether it evaluates the
    start state's forces and aux itself."""

    h: float
    alpha: float
    tol_q: float
    tol_h: float
    tol_r: float
    max_iter: int
    arm_height_m: float = 0.0
    simplified: bool = False
    evaluate_start: bool = False

    def as_array(self) -> np.ndarray:
        """The 9 entries in the C layout."""
        return np.array([self.h, self.alpha, self.tol_q, self.tol_h, self.tol_r, float(self.max_iter),
                         self.arm_height_m, 1.0 if self.simplified else 0.0, 1.0 if self.evaluate_start else 0.0])


@dataclass
class KernelState:
    """A state as the compiled step reads and writes it: z, ż, z̈, λ, and optionally the
    generalized force g = f + Bᵀλ [N, N·m], the mass matrix M (n × n) and the raw aux
    vector (:class:`AuxLayout`) at it."""

    z: np.ndarray
    zd: np.ndarray
    zdd: np.ndarray
    lam: np.ndarray
    g: np.ndarray | None = None
    M: np.ndarray | None = None
    aux: np.ndarray | None = None


@dataclass
class StepResult:
    """One compiled HHT-Newton step: ``code`` 0 converged, 1 no convergence in
    ``max_iter``, 2 singular Newton matrix, 3 non-finite residual; the end state (its g,
    M and aux included, aux as a dictionary of :meth:`CompiledSystem.aux_dict` when
    converged), the Newton iterations and the final residual."""

    code: int
    end: KernelState
    iterations: int
    residual: float
    aux: dict | None = None


#: ``RunResult.reason``: all steps done; an event check fired; Newton failed
RUN_DONE, RUN_EVENT, RUN_NEWTON_FAILED = 0, 1, 2


@dataclass
class RunResult:
    """What ``hht_run`` did: ``done`` steps committed with ``iterations`` Newton
    iterations in all, the stop ``reason`` (:data:`RUN_DONE`, :data:`RUN_EVENT`,
    :data:`RUN_NEWTON_FAILED`) and the last residual; ``end`` the state after the last
    committed step and ``ledger`` its energy ledger [J] (dissipated, actuator work,
    hydraulic, positive actuator work), both None when no step was done; ``armed`` the
    feet's armed flags after the run (0/1 per foot); ``trial`` the uncommitted step that
    fired an event check (reason :data:`RUN_EVENT`); ``start`` the start state's g, M
    and raw aux when the run evaluated them and did no step."""

    done: int
    iterations: int
    reason: int
    residual: float
    end: KernelState | None
    ledger: np.ndarray | None
    armed: np.ndarray
    trial: StepResult | None
    start: KernelState | None


@dataclass
class BuildInfo:
    """How the kernels were obtained: built (with timings [s]) or loaded from cache."""

    from_cache: bool
    seconds: float
    path: Path


class CompiledSystem:
    """The compiled h, B, M, f, Ct, Kt of one model in one formulation.

    Sizes: ``n`` coordinates z, ``m`` constraint rows (permanent ones first, then
    foot pins and multiplier unilateral constraints), ``nq`` absolute coordinates.
    """

    def __init__(self, model: Model, meta: dict, so_path: Path, info: BuildInfo):
        self.model = model
        self.meta = meta
        self.info = info
        self.formulation: str = meta["formulation"]
        self.n: int = meta["n"]
        self.m: int = meta["m"]
        self.nq: int = meta["nq"]
        self.coord_names: list[str] = meta["coord_names"]
        self.z_index = np.array(meta["z_index"], dtype=int)
        self.z_names = [self.coord_names[k] for k in self.z_index]
        self.removed: list[int] = meta["removed"]
        self.param_names: list[str] = [p[0] for p in meta["params"]]
        self.param_index = {nm: i for i, nm in enumerate(self.param_names)}
        self.param_defaults = np.array([p[1] for p in meta["params"]], dtype=float)
        # each element parameter's valid range at run time (Element.runtime_bounds);
        # the state's own entries (gravity, pin targets, flags, anchors) are unbounded
        lo = np.full(len(self.param_names), -np.inf)
        hi = np.full(len(self.param_names), np.inf)
        for el in model.elements:
            for key, (a, b) in el.runtime_bounds().items():
                i = self.param_index.get(f"{el.name}.{key}")
                if i is not None:
                    lo[i], hi[i] = a, b
        self.param_bounds = (lo, hi)
        self.rows: list[tuple[str, str, str]] = [tuple(r) for r in meta["rows"]]
        self.perm_rows = np.array([i for i, r in enumerate(self.rows) if r[1] == "perm"], dtype=int)
        self.pin_rows: dict[str, list[int]] = {}
        self.multiplier_rows: dict[str, int] = {}
        for i, (_label, kind, owner) in enumerate(self.rows):
            if kind == "pin":
                self.pin_rows.setdefault(owner, []).append(i)
            elif kind == "multiplier":
                self.multiplier_rows[owner] = i
        self.unilateral_names: list[str] = meta["unilateral"]
        self.masses = np.array(meta["masses"])
        self._rows_cache: dict[frozenset, np.ndarray] = {}
        self._index = {nm: i for i, nm in enumerate(self.coord_names)}
        fns = codegen.load_functions(so_path, ["dyn", "aux", "phi"], {"dyn": 5, "aux": 3, "phi": 2})
        self._fns = fns
        step = fns["_lib"].hht_solve
        step.argtypes = [ctypes.c_void_p] * 7 + [ctypes.c_int] + [ctypes.c_void_p] * 10
        step.restype = ctypes.c_int
        self._step = step
        sf = fns["_lib"].state_forces
        sf.argtypes = [ctypes.c_void_p] * 9
        sf.restype = None
        self._state_forces = sf
        run = fns["_lib"].hht_run
        run.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_int] + [ctypes.c_void_p] * 10 + [
            ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
            ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
        run.restype = ctypes.c_int
        self._run = run
        ctl = fns["_lib_nogil"].control_run  # the long call: other threads run meanwhile
        ctl.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                        ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_int, ctypes.c_void_p,
                        ctypes.c_void_p]
        ctl.restype = ctypes.c_int
        #: ``control_step.c::control_run`` (called through solver/control.py)
        self.control_fn = ctl
        batch = fns["_lib_nogil"].control_run_batch
        batch.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_int]
        batch.restype = ctypes.c_int
        #: ``control_step.c::control_run_batch``: many simulators' control_run calls on
        #: threads, in one call without the GIL (amputee_gym.env.batched_vec_env)
        self.control_batch_fn = batch
        #: its address: the same for every CompiledSystem of one compiled model, whose
        #: simulators' calls one batched call can take together
        self.control_batch_addr = ctypes.cast(batch, ctypes.c_void_p).value
        layout = (ctypes.c_int * 2)()
        fns["_lib"].control_batch_layout(layout)
        #: (int64 words per job row, the most threads) of control_run_batch
        self.control_batch_layout = (int(layout[0]), int(layout[1]))
        n, m, nq, nu = self.n, self.m, self.nq, len(self.unilateral_names)
        #: where the aux vector keeps its entries
        self.aux_layout = AuxLayout(nq, nu, tuple(meta.get("aux_extra", ())))
        #: the named actuators whose positive work the ledger books apart
        self.work_names: list[str] = list(meta.get("work", ()))
        #: whether the kernels read the terrain (a model with ground contact)
        self.uses_terrain: bool = bool(meta.get("terrain", False))
        ms = fns["_lib"].muscle_step
        ms.argtypes = [ctypes.c_int] + [ctypes.c_void_p] * 7 + [ctypes.c_double, ctypes.c_void_p]
        ms.restype = ctypes.c_int
        #: ``muscle/muscle_step.c::muscle_step``: the muscles' step (solver/muscles.py)
        self.muscle_step_fn = ms
        rx = fns["_lib"].reflex_step
        rx.argtypes = [ctypes.c_int, ctypes.c_double] + [ctypes.c_void_p] * 6 + [ctypes.c_int] + [ctypes.c_void_p] * 3
        rx.restype = ctypes.c_int
        #: ``control/reflex_step.c::reflex_step``: the reflex person's step (control/reflex.py)
        self.reflex_step_fn = rx
        bind = fns["_lib"].terrain_bind
        bind.argtypes = [ctypes.c_void_p]
        bind.restype = None
        self._terrain_bind = bind
        self._terrain = np.zeros(3)  # [n, x0, dx, heights...]: level ground until set_terrain
        self._terrain_ptr = self._terrain.ctypes.data
        na = self.aux_layout.size
        self._dyn_out = np.zeros(4 * n * n + n + m + m * n)
        self._aux_out = np.zeros(na)
        self._phi_out = np.zeros(nq * n)
        o = self._dyn_out
        k = 0
        self.M = o[k:k + n * n].reshape(n, n); k += n * n
        self.f = o[k:k + n]; k += n
        self.Ct = o[k:k + n * n].reshape(n, n); k += n * n
        self.Kf = o[k:k + n * n].reshape(n, n); k += n * n
        self.Km = o[k:k + n * n].reshape(n, n); k += n * n
        self.h = o[k:k + m]; k += m
        self.B = o[k:k + m * n].reshape(m, n); k += m * n
        self._empty = np.zeros(1)
        # persistent input buffers with cached addresses: a ctypes call with plain
        # integers costs ~1 µs, building pointers from arrays costs several
        self._in = [np.zeros(max(n, 1)), np.zeros(max(n, 1)), np.zeros(max(n, 1)), np.zeros(max(m, 1)),
                    np.zeros(max(len(self.param_names), 1))]
        self._in_ptr = [b.ctypes.data for b in self._in]
        self._dyn_ptr = self._dyn_out.ctypes.data
        self._aux_ptr = self._aux_out.ctypes.data
        self._phi_ptr = self._phi_out.ctypes.data
        # buffers of the compiled HHT step
        nn = max(n, 1)
        self._st_in = [np.zeros(nn), np.zeros(nn), np.zeros(nn), np.zeros(nn), np.zeros(nn * nn),
                       np.zeros(max(len(self.param_names), 1)), np.zeros(max(m, 1), dtype=np.int32), np.zeros(8)]
        self._st_out = [np.zeros(nn), np.zeros(nn), np.zeros(nn), np.zeros(max(m, 1)), np.zeros(nn),
                        np.zeros(nn * nn), np.zeros(2), np.zeros(na)]
        # the compiled step's workspace (dyn outputs and Newton matrix), kept all zero
        # between calls; like the buffers above it makes one CompiledSystem's steps
        # non-reentrant (one thread at a time)
        self._work = np.zeros(4 * nn * nn + nn + 2 * max(m, 1) + max(m, 1) * nn + (nn + m) ** 2)
        self._st_ptr = [b.ctypes.data for b in self._st_in] + [b.ctypes.data for b in self._st_out] \
            + [self._work.ctypes.data]
        # buffers of hht_run, in its argument order (rows, settings, p, z, zd, zdd, lam,
        # g, M, aux, ledger, unilateral flags, foot flags, info): measured, taking the
        # addresses of fresh arrays cost ~3 µs each, 50 µs a call, 15 % of an env step
        nf = len(self.model.feet)
        self._run_buf = [np.zeros(max(m, 1), dtype=np.int32), np.zeros(9), np.zeros(max(len(self.param_names), 1)),
                         np.zeros(nn), np.zeros(nn), np.zeros(nn), np.zeros(max(m, 1)), np.zeros(nn),
                         np.zeros(nn * nn), np.zeros(na), np.zeros(5 + len(self.work_names)),
                         np.zeros(max(3 * nu, 1)), np.zeros(max(4 * nf, 1)), np.zeros(4),
                         np.zeros(4 * nn + max(m, 1) + nn * nn + na + 2),  # the trial
                         np.zeros(max(6 * len(model.elements), 1))]  # the contacts' flags
        self._run_ptr = [b.ctypes.data for b in self._run_buf]

    # ---- parameters --------------------------------------------------------------------
    def rows_for(self, active: frozenset[str]) -> np.ndarray:
        """The constraint rows in force for an active set (cached)."""
        r = self._rows_cache.get(active)
        if r is None:
            rows = list(self.perm_rows)
            for name, idx in self.pin_rows.items():
                if name in active:
                    rows += idx
            for name, i in self.multiplier_rows.items():
                if name in active:
                    rows.append(i)
            r = np.array(sorted(rows), dtype=int)
            r.setflags(write=False)
            self._rows_cache[active] = r
        return r

    def default_params(self, slope: float | None = None) -> np.ndarray:
        """The runtime parameter vector, with the model's gravity at ``slope`` [rad]."""
        p = self.param_defaults.copy()
        gx, gy = self.model.gravity_vector(slope)
        p[self.param_index["gravity.x"]] = gx
        p[self.param_index["gravity.y"]] = gy
        return p

    def param(self, name: str) -> int:
        """Index of the runtime parameter ``name``."""
        try:
            return self.param_index[name]
        except KeyError:
            raise KeyError(f"no runtime parameter {name!r}; parameters are {self.param_names}") from None

    @staticmethod
    def _ptr(a: np.ndarray) -> int:
        return a.ctypes.data

    # ---- terrain -----------------------------------------------------------------------
    def set_terrain(self, buffer: np.ndarray) -> None:
        """Use the terrain ``buffer`` ([n, x0, dx, heights…], :meth:`Terrain.buffer`) in
        every kernel call of this object from now on; no rebuild."""
        buf = np.ascontiguousarray(buffer, dtype=float)
        if buf.ndim != 1 or buf.size < 3 or int(buf[0]) != buf.size - 3:
            raise ValueError("a terrain buffer is [n, x0, dx, y_0 … y_(n-1)] (amputee_gym.model.terrain.Terrain)")
        self._terrain = buf
        self._terrain_ptr = buf.ctypes.data
        self.bind()

    @property
    def terrain_ptr(self) -> int:
        """The address of the terrain buffer the kernels read for this object (0, level
        ground, where the model has no ground contact)."""
        return self._terrain_ptr if self.uses_terrain else 0

    def bind(self) -> None:
        """Point the kernels at this object's terrain (a per-thread pointer in the
        shared library, which other CompiledSystems of the same model also use)."""
        if self.uses_terrain:
            self._terrain_bind(self._terrain.ctypes.data)

    # ---- kernels -----------------------------------------------------------------------
    def evaluate(self, z: np.ndarray, zd: np.ndarray, zdd: np.ndarray, lam: np.ndarray, p: np.ndarray) -> None:
        """Fill ``M, f, Ct, Kf, Km, h, B`` (views owned by this object) at a state.

        ``Kf = ∂f/∂z + ∂(Bᵀλ)/∂z`` and ``Km = ∂(M z̈)/∂z``. Arrays must be float64 and
        contiguous.
        """
        b = self._in
        b[0][: self.n] = z
        b[1][: self.n] = zd
        b[2][: self.n] = zdd
        b[3][: self.m] = lam
        b[4][: len(p)] = p
        ip = self._in_ptr
        self.bind()
        self._fns["dyn"](ip[0], ip[1], ip[2], ip[3], ip[4], self._dyn_ptr)

    def hht_solve(self, start: KernelState, p: np.ndarray, rows: np.ndarray, settings: KernelSettings,
                  a0: np.ndarray, lam0: np.ndarray) -> StepResult:
        """The compiled HHT-Newton step (``hht_step.c``) from ``start`` (its g and M
        required) with the constraint rows ``rows``, Newton started from z̈ = ``a0`` and
        λ = ``lam0``."""
        n, m = self.n, self.m
        i = self._st_in
        i[0][:n] = start.z
        i[1][:n] = start.zd
        i[2][:n] = start.zdd
        i[3][:n] = start.g
        i[4][: n * n] = start.M.ravel()
        i[5][: len(p)] = p
        na = len(rows)
        i[6][:na] = rows
        i[7][:] = settings.as_array()[:8]
        o = self._st_out
        o[2][:n] = a0
        o[3][:m] = lam0
        P = self._st_ptr
        self.bind()
        code = self._step(P[0], P[1], P[2], P[3], P[4], P[5], P[6], na, P[7], P[8], P[9], P[10], P[11], P[12],
                          P[13], P[14], P[15], P[16])
        raw = o[7].copy()
        end = KernelState(o[0][:n].copy(), o[1][:n].copy(), o[2][:n].copy(), o[3][:m].copy(), o[4][:n].copy(),
                          o[5][: n * n].reshape(n, n).copy(), raw)
        return StepResult(code, end, int(o[6][0]), float(o[6][1]), self.aux_dict(raw) if code == 0 else None)

    def hht_run(self, n_steps: int, rows: np.ndarray, settings: KernelSettings, p: np.ndarray, start: KernelState,
                ledger: np.ndarray, uni: np.ndarray, feet: np.ndarray,
                contacts: np.ndarray | None = None,
                record: tuple[np.ndarray, np.ndarray] | None = None) -> RunResult:
        """Up to ``n_steps`` event-free compiled steps (``hht_step.c::hht_run``) from
        ``start`` with the energy ledger ``ledger`` [J]; the inputs are not modified.
        ``start``'s g, M and aux are read unless ``settings.evaluate_start``. ``uni`` and
        ``feet`` are the event checks' flags (per unilateral [mode, sign, row], per foot
        [mode, y index, y row, armed]; see ``hht_step.c``), ``contacts`` the stick-slip
        contacts' (per contact [stick, dir, delta, margin and slip-rate aux indices, every
        onset]).
        ``ledger``: [dissipated, actuator work, hydraulic, positive actuator work,
        friction, positive work of each of :attr:`work_names`] [J]. ``record``: (``rec``,
        an int32 array of indices into the raw aux vector followed by λ; ``out``, a
        C-contiguous float array of at least ``n_steps`` rows of ``len(rec)``): row k of
        ``out`` gets those values after the k-th committed step. Recording only copies."""
        n, m = self.n, self.m
        B = self._run_buf
        na = len(rows)
        B[0][:na] = rows
        B[1][:] = settings.as_array()
        B[2][: len(p)] = p
        B[3][:n] = start.z
        B[4][:n] = start.zd
        B[5][:n] = start.zdd
        B[6][:m] = start.lam
        if not settings.evaluate_start:
            B[7][:n] = start.g
            B[8][: n * n] = start.M.ravel()
            B[9][:] = start.aux
        B[10][:] = ledger
        B[11][: len(uni)] = uni
        B[12][: len(feet)] = feet
        nc = 0 if contacts is None else len(contacts)
        if nc:
            B[15][:nc] = contacts
        P = self._run_ptr
        nrec, rec_ptr, out_ptr = 0, None, None
        if record is not None:
            rec, out = record
            if rec.dtype != np.int32 or out.dtype != np.float64 or not out.flags.c_contiguous \
                    or out.size < int(n_steps) * len(rec):
                raise ValueError(f"hht_run record: rec must be int32 and out a C-contiguous float64 array of at least "
                                 f"{int(n_steps)} x {len(rec)} entries")
            nrec, rec_ptr, out_ptr = len(rec), rec.ctypes.data, out.ctypes.data
        self.bind()
        self._run(int(n_steps), P[0], na, P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8], P[9], P[10],
                  len(uni) // 3, P[11], len(feet) // 4, P[12], P[13], self._st_ptr[-1], P[14], nc // 6, P[15],
                  nrec, rec_ptr, out_ptr)
        info = B[13]
        done, reason = int(info[0]), int(info[2])
        end = evaluated = None
        ledger_out = None
        if settings.evaluate_start and not done:  # the start state's evaluation, for the event logic
            evaluated = KernelState(start.z, start.zd, start.zdd, start.lam, B[7][:n].copy(),
                                    B[8][: n * n].reshape(n, n).copy(), B[9].copy())
        if done:
            end = KernelState(B[3][:n].copy(), B[4][:n].copy(), B[5][:n].copy(), B[6][:m].copy(), B[7][:n].copy(),
                              B[8][: n * n].reshape(n, n).copy(), B[9].copy())
            ledger_out = B[10].copy()
        trial = None
        if reason == RUN_EVENT:
            t = B[14]
            k = 3 * n + m + n + n * n
            nx = self.aux_layout.size
            raw = t[k:k + nx].copy()
            trial = StepResult(0, KernelState(t[:n].copy(), t[n:2 * n].copy(), t[2 * n:3 * n].copy(),
                                              t[3 * n:3 * n + m].copy(), t[3 * n + m:4 * n + m].copy(),
                                              t[4 * n + m:k].reshape(n, n).copy(), raw),
                               int(t[k + nx]), float(t[k + nx + 1]), self.aux_dict(raw))
        return RunResult(done, int(info[1]), reason, float(info[3]), end, ledger_out, B[12][3:len(feet):4].copy(),
                         trial, evaluated)

    @property
    def work_ptr(self) -> int:
        """The address of the compiled step's workspace (zero between calls)."""
        return self._st_ptr[-1]

    def state_forces(self, z: np.ndarray, zd: np.ndarray, zdd: np.ndarray, lam: np.ndarray,
                     p: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict]:
        """(g = f + Bᵀλ [N, N·m], M, aux dict) at a state, from the compiled step's own
        routine (``hht_step.c::state_forces``): the same bits as within ``hht_run``."""
        n, m = self.n, self.m
        B = self._run_buf
        B[3][:n] = z
        B[4][:n] = zd
        B[5][:n] = zdd
        B[6][:m] = lam
        B[2][: len(p)] = p
        P = self._run_ptr
        self.bind()
        self._state_forces(P[3], P[4], P[5], P[6], P[2], P[7], P[8], P[9], self._st_ptr[-1])
        return B[7][:n].copy(), B[8][: n * n].reshape(n, n).copy(), self.aux_dict(B[9].copy())

    def aux(self, z: np.ndarray, zd: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray | float]:
        """Absolute q [m, rad], q̇, V [J], dissipated power [W], actuator power [W],
        unilateral H and Ḣ at a state (fresh arrays)."""
        b = self._in
        b[0][: self.n] = z
        b[1][: self.n] = zd
        b[4][: len(p)] = p
        ip = self._in_ptr
        self.bind()
        self._fns["aux"](ip[0], ip[1], ip[4], self._aux_ptr)
        return self.aux_dict(self._aux_out.copy())

    def aux_dict(self, o: np.ndarray) -> dict[str, np.ndarray | float]:
        """The aux dictionary over a raw aux vector ``o``, which it keeps as ``"raw"``:
        its arrays are views of ``o``, so ``o`` must be a fresh array owned by the caller."""
        L = self.aux_layout
        V, P_diss, P_act, P_hyd = o[L.powers].tolist()
        return {
            "q": o[L.q], "qd": o[L.qd], "V": V, "P_diss": P_diss, "P_act": P_act, "P_hyd": P_hyd,
            "H": o[L.H], "Hd": o[L.Hd], "raw": o,
        }

    def output(self, aux: dict, name: str) -> float:
        """The kernel output ``name`` (``"<element>.<key>"``, ``"P_fric"`` or
        ``"work:<actuator>"``) from an aux dictionary."""
        return float(aux["raw"][self.aux_layout.index(name)])

    def positions(self, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Absolute coordinates q [m, rad] at z."""
        b = self._in
        b[0][: self.n] = z
        b[4][: len(p)] = p
        ip = self._in_ptr
        self.bind()
        self._fns["aux"](ip[0], ip[1], ip[4], self._aux_ptr)
        return self._aux_out[: self.nq].copy()

    def phi_jacobian(self, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Φ = ∂q/∂z (nq × n)."""
        b = self._in
        b[0][: self.n] = z
        b[4][: len(p)] = p
        self.bind()
        self._fns["phi"](self._in_ptr[0], self._in_ptr[4], self._phi_ptr)
        return self._phi_out.reshape(self.nq, self.n).copy()

    def z_from_q(self, q: np.ndarray) -> np.ndarray:
        """The coordinates z taken from absolute coordinates q."""
        return np.ascontiguousarray(q[self.z_index], dtype=float)

    def kinetic_energy(self, zd: np.ndarray) -> float:
        """T = ½ żᵀ M ż [J] (M as last evaluated)."""
        return 0.5 * float(zd @ self.M @ zd)

    def index(self, node: str, coord: str) -> int:
        """Index in q of the absolute coordinate ``coord`` of ``node``."""
        try:
            return self._index[f"{node}.{coord}"]
        except KeyError:
            raise KeyError(f"no coordinate {node}.{coord}; nodes are {self.model.nodes}") from None


def _build(model: Model, formulation: str, out_dir: Path, say: Callable[[str], None]) -> dict:
    """Generate the model's kernels (or take them from the kernel-source cache), append
    the compiled step, and compile; returns the entry's metadata."""
    root = out_dir.parent
    src_path = root / f"kernels-{formulation}-{kernel_source_key(model, formulation)}.json"
    cached = None
    if _private_file(src_path):
        try:
            cached = json.loads(src_path.read_text())
            if not (isinstance(cached, dict) and isinstance(cached.get("src"), str)
                    and isinstance(cached.get("meta"), dict)):
                cached = None
        except (OSError, json.JSONDecodeError):
            cached = None
    if cached is None:
        src, meta = _generate(model, formulation, say)
        tmp = root / f".{src_path.name}.{os.getpid()}.tmp"
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0), 0o600)
        with os.fdopen(fd, "w") as f:
            json.dump({"src": src, "meta": meta}, f)
        os.replace(tmp, src_path)
    else:
        src, meta = cached["src"], cached["meta"]
        say("kernels from the kernel-source cache")
    src += "\n" + STEP_TEXT
    say(f"compiling {len(src) // 1024} KiB of C")
    codegen.compile_shared(src, out_dir)
    return meta


def _generate(model: Model, formulation: str, say: Callable[[str], None]) -> tuple[str, dict]:
    """The model's generated C kernels (without the compiled step) and their metadata."""
    import sympy as sp

    from .symbolic import derive

    sysm = derive(model, formulation, progress=say)
    n = len(sysm.z)
    say("generating C (common subexpressions)")
    p_syms = [s for _, s, _ in sysm.params]
    dyn_out = list(sysm.M) + list(sysm.f) + list(sysm.Ct) + list(sysm.Kf) + list(sysm.Km) + list(sysm.h) + list(sysm.B)
    nq = len(sysm.phi)
    has_friction = sp.sympify(sysm.P_fric) != 0
    extra = (["P_fric"] if has_friction else []) + [f"work:{nm}" for nm, _ in sysm.work] \
        + [nm for nm, _ in sysm.outputs]
    layout = AuxLayout(nq, len(model.unilateral), tuple(extra))
    work_aux = [layout.index(f"work:{nm}") for nm, _ in sysm.work]
    src = (f"#define NZ {n}\n#define NM {len(sysm.rows)}\n#define NPAR {len(p_syms)}\n"
           f"#define NAUX {layout.size}\n"
           f"#define AUX_P {layout.powers.start}\n#define AUX_H {layout.H.start}\n"
           f"#define AUX_FRIC {layout.index('P_fric') if has_friction else -1}\n"
           f"#define NWORK {len(work_aux)}\n"
           f"static const int WORK_AUX[{max(len(work_aux), 1)}] = {{{', '.join(map(str, work_aux)) or '0'}}};\n\n")
    src += TERRAIN_TEXT
    newton = [sp.sympify(a) != 0 or sp.sympify(b) != 0 or sp.sympify(c) != 0 or sp.sympify(d) != 0
              for a, b, c, d in zip(sysm.M, sysm.Ct, sysm.Kf, sysm.Km)]
    src += codegen.sparsity_pattern("MPAT", list(sysm.M), n)
    src += codegen.sparsity_pattern("JPAT", [1 if x else 0 for x in newton], n)
    src += codegen.sparsity_pattern("BPAT", list(sysm.B), n) + "\n"
    # dyn leaves structural zeros unwritten: its callers zero the output once
    args = [("z", sysm.z), ("zd", sysm.zd), ("zdd", sysm.zdd), ("lam", sysm.lam), ("p", p_syms)]
    src += codegen.c_function("dyn", args, dyn_out, write_zeros=False)
    # the residual's terms alone (M, f, h, B in dyn's places; the tangents left as they
    # were): simplified Newton's iterations that keep their factors need no more
    tangents = [0] * (3 * n * n)
    src += codegen.c_function("resid", args, list(sysm.M) + list(sysm.f) + tangents + list(sysm.h) + list(sysm.B),
                              write_zeros=False)
    aux_out = list(sysm.phi) + list(sysm.Phi * sp.Matrix(sysm.zd)) + [sysm.V, sysm.P_diss, sysm.P_act, sysm.P_hyd] \
        + list(sysm.H) + list(sysm.Hd) + ([sysm.P_fric] if has_friction else []) + [e for _, e in sysm.work] \
        + [e for _, e in sysm.outputs]
    src += codegen.c_function("aux", [("z", sysm.z), ("zd", sysm.zd), ("p", p_syms)], aux_out)
    src += codegen.c_function("phi", [("z", sysm.z), ("p", p_syms)], list(sysm.Phi))
    return src, {
        "model": model.name, "formulation": formulation, "generator": GENERATOR_VERSION,
        "n": n, "m": len(sysm.rows), "nq": len(sysm.phi), "coord_names": sysm.coord_names,
        "z_index": sysm.z_index, "removed": sysm.removed,
        "params": [(nm, d) for nm, _, d in sysm.params],
        "rows": [(r.label, r.kind, r.owner) for r in sysm.rows],
        "unilateral": [u.name for u in model.unilateral], "masses": sysm.masses,
        "aux_extra": extra, "work": [nm for nm, _ in sysm.work],
        "terrain": uses_terrain(list(dyn_out) + aux_out),
    }


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class CacheError(RuntimeError):
    """The equation cache directory cannot be used safely. Names the path, what is
    wrong with it, and what would fix it."""




def _check_private_dir(path: Path, what: str) -> None:
    """Refuse a directory another user could write into (as ssh refuses such key
    files): it must be a directory, owned by this user, not writable by group or
    others, and writable by this user."""
    try:
        st = os.stat(path)
    except OSError as exc:
        raise CacheError(f"{what} {path} cannot be read ({exc.strerror}); set AMPUTEE_GYM_CACHE to a directory "
                         "of your own") from None
    if not stat.S_ISDIR(st.st_mode):
        raise CacheError(f"{what} {path} is not a directory; remove it, or set AMPUTEE_GYM_CACHE to a directory")
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise CacheError(f"{what} {path} is owned by uid {st.st_uid}, not by you (uid {os.getuid()}): compiled "
                         "code from it would run as you; set AMPUTEE_GYM_CACHE to a directory of your own")
    if st.st_mode & 0o022:
        raise CacheError(f"{what} {path} is writable by group or others (mode {stat.S_IMODE(st.st_mode):o}): "
                         f"compiled code from it would run as you; chmod 700 {path}")
    if not os.access(path, os.W_OK | os.X_OK):
        raise CacheError(f"{what} {path} is not writable; make it writable, or set AMPUTEE_GYM_CACHE to a "
                         "writable directory")


def secure_cache_root() -> Path:
    """The cache directory, created with mode 0700 if it is missing, and checked
    (:func:`_check_private_dir`); raises :class:`CacheError`."""
    root = cache_root()
    try:
        root.mkdir(mode=0o700, parents=True, exist_ok=True)
    except FileExistsError:
        raise CacheError(f"equation cache {root} exists and is not a directory; remove it, or set "
                         "AMPUTEE_GYM_CACHE to a directory") from None
    except OSError as exc:
        raise CacheError(f"equation cache {root} cannot be created ({exc.strerror}); set AMPUTEE_GYM_CACHE to a "
                         "writable directory") from None
    _check_private_dir(root, "equation cache")
    return root


def _private_file(path: Path) -> bool:
    """Whether ``path`` is a regular file (not a link) owned by this user and not
    writable by group or others."""
    try:
        st = os.lstat(path)
    except OSError:
        return False
    return (stat.S_ISREG(st.st_mode) and not st.st_mode & 0o022
            and (not hasattr(os, "getuid") or st.st_uid == os.getuid()))


def _entry_is_trusted(entry: Path) -> bool:
    """Whether a cache entry may be loaded: a real directory (not a link) owned by this
    user, not writable by group or others, holding private regular files."""
    try:
        st = os.lstat(entry)
    except OSError:
        return False
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode) or st.st_mode & 0o022:
        return False
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        return False
    return all(_private_file(entry / f) for f in ("meta.json", "kernels.so"))


def _load_entry(model: Model, final: Path, t0: float) -> CompiledSystem | None:
    """The cached entry if it is complete, intact and trusted; None otherwise (with a
    warning when an entry is there but corrupt or untrusted, which is then rebuilt)."""
    if not os.path.lexists(final):
        return None
    if not _entry_is_trusted(final):
        warnings.warn(f"amputee_gym: cache entry {final} is a link, or is not a private directory of regular files "
                      "owned by you; it is not loaded, and is rebuilt", RuntimeWarning, stacklevel=3)
        return None
    meta_path, so = final / "meta.json", final / "kernels.so"
    try:
        meta = json.loads(meta_path.read_text())
        if meta.get("so_sha256") != _sha256(so):
            raise ValueError("kernels.so does not match its recorded checksum (truncated or corrupt)")
        return CompiledSystem(model, meta, so, BuildInfo(True, time.perf_counter() - t0, final))
    except (OSError, json.JSONDecodeError, KeyError, ValueError, AttributeError) as exc:
        warnings.warn(f"amputee_gym: cache entry {final} is unreadable ({exc}); rebuilding it", RuntimeWarning,
                      stacklevel=3)
        return None


def _remove(path: Path) -> None:
    """Remove a file, a link or a directory tree (a link is removed, not followed)."""
    if path.is_symlink() or path.is_file():
        path.unlink(missing_ok=True)
    elif path.exists():
        shutil.rmtree(path, ignore_errors=True)


def _sweep_abandoned_builds(root: Path) -> None:
    """Remove the temporary build folders of builder processes that no longer run."""
    for tmp in root.glob(".build-*"):
        try:
            pid = int(tmp.name.split("-")[1])
        except (IndexError, ValueError):
            continue
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            _remove(tmp)
        except PermissionError:
            pass


def compile_model(model: Model, formulation: str = "reduced", rebuild: bool = False) -> CompiledSystem:
    """The compiled equations of ``model``, from the cache when they are there.

    An entry's path is made of the formulation and the cache key (a hash of the
    model's equations, the generator version, the compiled step and the compiler
    flags) alone, never of text from the model file. The cache directory must be the
    user's own and not writable by others; entries that are links, or not private to
    the user, are never loaded.

    Processes that start cold at once build once: a file lock per cache key makes the
    others wait, then load the published entry. Entries are published atomically
    (built in a temporary directory, then renamed) and carry a checksum of their
    ``.so``, so a truncated file is detected and rebuilt.
    """
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation={formulation!r}; valid: {FORMULATIONS}")
    t0 = time.perf_counter()
    key = cache_key(model, formulation)
    root = secure_cache_root()
    final = root / f"{formulation}-{key}"
    if not rebuild:
        hit = _load_entry(model, final, t0)
        if hit is not None:
            return hit
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(root / f".{final.name}.lock", flags, 0o600)
    except OSError as exc:
        raise CacheError(f"cannot open the lock file of cache entry {final} ({exc.strerror}); a link there is "
                         "refused; remove it, or set AMPUTEE_GYM_CACHE to another directory") from None
    with os.fdopen(fd, "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # one builder per key; the others wait here
        try:
            if not rebuild:
                hit = _load_entry(model, final, t0)  # built by another process meanwhile
                if hit is not None:
                    return hit
            _sweep_abandoned_builds(root)
            tmp = Path(tempfile.mkdtemp(prefix=f".build-{os.getpid()}-", dir=root))
            try:
                meta = _build(model, formulation, tmp, _stderr_progress(f"{model.name} ({formulation})"))
                meta["so_sha256"] = _sha256(tmp / "kernels.so")
                (tmp / "meta.json").write_text(json.dumps(meta))
                if os.path.lexists(final):
                    _remove(final)
                os.replace(tmp, final)  # atomic: a reader sees the whole entry or none of it
            except BaseException:
                _remove(tmp)
                raise
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return CompiledSystem(model, meta, final / "kernels.so", BuildInfo(False, time.perf_counter() - t0, final))
