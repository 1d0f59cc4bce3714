"""The walker envs' shared argument checks: timing, damping bounds, solver settings,
reset noise, the process-wide options, and a simulator state given to an env. Each
names the argument and what would be valid; the typed records of :mod:`.config`, both
constructors, ``reset(options=...)`` and ``set_state`` call them.
"""

from __future__ import annotations

import reprlib
from typing import TYPE_CHECKING, Any

import numpy as np

from threadpoolctl import threadpool_limits

from ..equations.formulations import FORMULATIONS
from ..finite import is_number
from ..solver.hht import active_rows, setting_problem
from .actions import MAX_DAMPING_NS_M

if TYPE_CHECKING:
    from ..equations.compiled import CompiledSystem
    from ..model.model import Model
    from ..solver.state import State

#: HHT settings an env may override through ``solver``
SOLVER_OPTIONS = ("alpha", "tol_q", "tol_h", "tol_r", "max_iter", "max_cuts", "newton", "control")
#: the simulator time steps an env accepts [s]: finer is slow, coarser is garbage
SIM_DT_RANGE_S = (1e-5, 1e-2)
#: the longest control step [s] (50 steps a second is the default)
MAX_CONTROL_DT_S = 1.0
#: a start state whose constraints are off by more than this [m, rad] is refused
STATE_CONSTRAINT_TOL = 1e-6

_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 40
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = 6


def short(v: Any) -> str:
    """A bounded ``repr(v)`` for messages."""
    return _REPR.repr(v)


def check_timing(control_dt: Any, sim_dt: Any, max_sim_dt: float = SIM_DT_RANGE_S[1],
                 why: str = "the simulator's time step") -> int:
    """``control_dt`` and ``sim_dt`` [s]; returns the solver steps per control step."""
    for name, v in (("control_dt", control_dt), ("sim_dt", sim_dt)):
        if not (is_number(v) and v > 0):
            raise ValueError(f"{name}={short(v)} s must be a positive finite number")
    lo = SIM_DT_RANGE_S[0]
    if not lo <= sim_dt <= max_sim_dt:
        raise ValueError(f"sim_dt={sim_dt!r} s must lie in [{lo:g}, {max_sim_dt:g}] s ({why})")
    if control_dt > MAX_CONTROL_DT_S:
        raise ValueError(f"control_dt={control_dt!r} s must be a positive finite number of at most "
                         f"{MAX_CONTROL_DT_S:g} s (the time between actions)")
    if control_dt < sim_dt:
        raise ValueError(f"control_dt={control_dt} s and sim_dt={sim_dt} s must satisfy control_dt >= sim_dt")
    n_sub = control_dt / sim_dt
    if abs(n_sub - round(n_sub)) > 1e-9:
        raise ValueError(f"control_dt={control_dt} s must be a whole number of sim_dt={sim_dt} s steps")
    return int(round(n_sub))


def check_damping_bounds(bounds: Any) -> tuple[float, float]:
    """``damping_bounds`` [N·s/m]: two finite numbers with 0 <= low < high <= :data:`MAX_DAMPING_NS_M`."""
    if not (isinstance(bounds, (tuple, list)) and len(bounds) == 2 and all(is_number(b) for b in bounds)
            and 0 <= bounds[0] < bounds[1] <= MAX_DAMPING_NS_M):
        raise ValueError(f"damping_bounds={short(bounds)} must be two finite numbers with 0 <= low < high <= "
                         f"{MAX_DAMPING_NS_M:g} (N s/m)")
    return float(bounds[0]), float(bounds[1])


def check_solver(solver: Any) -> dict[str, Any]:
    """``solver``: None or a mapping of :data:`SOLVER_OPTIONS` to values in their ranges."""
    if solver is None:
        return {}
    if not isinstance(solver, dict):
        raise ValueError(f"solver={short(solver)} must be a mapping of HHT settings; valid keys: "
                         f"{', '.join(SOLVER_OPTIONS)}")
    bad = [k for k in solver if k not in SOLVER_OPTIONS]
    if bad:
        raise ValueError(f"solver settings {short(sorted(map(str, bad)))} unknown; valid: {', '.join(SOLVER_OPTIONS)}")
    for k, v in solver.items():
        problem = setting_problem(k, v)
        if problem is not None:
            sep = "" if problem.startswith(";") else " "
            raise ValueError(f"solver[{k!r}] = {short(v)}{sep}{problem}")
    return dict(solver)


def check_noise_scale(scale: Any) -> float:
    """``reset_noise_scale`` [rad, rad/s]: a finite number in [0, 0.5]."""
    if not (is_number(scale) and 0 <= scale <= 0.5):
        raise ValueError(f"reset_noise_scale={short(scale)} must be a number in [0, 0.5] (rad and rad/s; 0 turns the "
                         "noise off)")
    return float(scale)


def check_action_noise(sigma: Any) -> float:
    """``action_noise`` [the action's normalised units]: a finite number in [0, 1]."""
    if not (is_number(sigma) and 0 <= sigma <= 1):
        raise ValueError(f"action_noise={short(sigma)} must be a number in [0, 1] (the standard deviation of "
                         "Gaussian noise on the action's [-1, 1] entries; 0 turns it off)")
    return float(sigma)


def check_common(render_mode: Any, render_modes: list[str], gait_samples: Any, formulation: Any,
                 blas_threads: Any) -> None:
    """The arguments every walker env takes: ``render_mode``, ``gait_samples``,
    ``formulation`` and ``blas_threads`` (which it applies: the event solves are small
    dense systems, and BLAS threads only contend with the other env workers;
    process-wide, as every thread limit is)."""
    if render_mode is not None and (not isinstance(render_mode, str) or render_mode not in render_modes):
        raise ValueError(f"render_mode={short(render_mode)}; valid: {render_modes} or None")
    if not isinstance(gait_samples, bool):
        raise ValueError(f"gait_samples={short(gait_samples)} must be True or False (whether the gait lab samples "
                         "every solver step)")
    if not isinstance(formulation, str) or formulation not in FORMULATIONS:
        raise ValueError(f"formulation={short(formulation)}; valid: {FORMULATIONS}")
    if blas_threads is not None:
        if isinstance(blas_threads, bool) or not isinstance(blas_threads, int) or not 1 <= blas_threads <= 1024:
            raise ValueError(f"blas_threads={short(blas_threads)} must be an integer >= 1, or None to leave BLAS "
                             "alone")
        threadpool_limits(limits=int(blas_threads), user_api="blas")


def check_sim_state(cs: "CompiledSystem", model: "Model", s: "State", what: str, consistent: bool) -> None:
    """Refuse a simulator state that is not one of this env's model: arrays of the
    wrong shape or type, non-finite numbers, unknown names in the active set, and
    (``consistent``) positions off their constraints. ``what`` names the state in the
    message."""
    name = model.name
    for key in ("z", "p"):
        if not isinstance(getattr(s, key), np.ndarray):
            raise ValueError(f"{what}: {key} is a {type(getattr(s, key)).__name__}; the env's model {name!r} "
                             "needs float arrays")
    if s.z.shape != (cs.n,) or s.p.shape != cs.param_defaults.shape:
        raise ValueError(f"{what} has {s.z.size} coordinates and {s.p.size} parameters; the env's model "
                         f"{name!r} has {cs.n} and {cs.param_defaults.size}")
    for key, n in (("z", cs.n), ("zd", cs.n), ("zdd", cs.n), ("lam", cs.m), ("p", cs.param_defaults.size)):
        a = getattr(s, key)
        if not isinstance(a, np.ndarray):
            raise ValueError(f"{what}: {key} is a {type(a).__name__}; the env's model {name!r} needs float "
                             f"arrays of shape ({n},)")
        if a.shape != (n,) or a.dtype.kind != "f":
            raise ValueError(f"{what}: {key} has shape {a.shape} and dtype {a.dtype}; the env's model {name!r} "
                             f"needs float arrays of shape ({n},)")
    if not all(np.all(np.isfinite(a)) for a in (s.z, s.zd, s.zdd, s.lam, s.p)):
        raise ValueError(f"{what} has non-finite coordinates, rates or parameters; every coordinate, rate, "
                         "multiplier and parameter must be a finite number")
    if not is_number(s.t):
        raise ValueError(f"{what}: t = {short(s.t)} s must be a finite number")
    valid = {p.name for p in model.pins} | {u.name for u in model.unilateral}
    unknown = sorted(str(a) for a in s.active if a not in valid) if isinstance(s.active, frozenset) else None
    if unknown is None:
        raise ValueError(f"{what}: active is a {type(s.active).__name__}; give a frozenset of names from "
                         f"{sorted(valid)}")
    if unknown:
        raise ValueError(f"{what}: active names {short(unknown)} unknown; valid: {sorted(valid)}")
    if consistent:
        rows = active_rows(cs, s.active)
        cs.evaluate(s.z, s.zd, np.zeros(cs.n), np.zeros(cs.m), s.p)
        h = np.abs(cs.h[rows]) if len(rows) else np.zeros(0)
        worst = float(h.max(initial=0.0))
        if not worst <= STATE_CONSTRAINT_TOL:
            label = cs.rows[rows[int(np.argmax(h))]][0]
            raise ValueError(f"{what} violates its constraints (|h| = {worst:.3g} on row {label}, more than "
                             f"{STATE_CONSTRAINT_TOL:g}); give a consistent state (the env's sim.get_state(), "
                             "or a gait's section state)")


def check_made_under(made_under: Any, names: tuple[str, ...], kwargs: dict[str, Any]) -> None:
    """Refuse a state's ``made_under`` (pairs of argument and value) that does not name
    ``names`` or holds another value than the env's ``kwargs``, naming the first
    argument that differs."""
    given = dict(made_under) if isinstance(made_under, tuple) else None
    if given is not None:  # a state made before an argument existed was made under its default, None
        given.update({k: None for k in names if k not in given and kwargs[k] is None})
    if given is None or set(given) != set(names):
        raise ValueError(f"set_state: the state's made_under names {short(sorted(given or (), key=repr))}; this env's "
                         f"states are made under {list(names)}: give a state its get_state made")
    differ = [k for k in names if not _same(given[k], kwargs[k])]
    if differ:
        k = differ[0]
        more = f" (and {len(differ) - 1} more: {differ[1:]})" if len(differ) > 1 else ""
        raise ValueError(f"set_state: the state was made under {k}={short(given[k])}, this env has "
                         f"{k}={short(kwargs[k])}{more}; give a state of an env built with the same arguments")


def _same(a: Any, b: Any) -> bool:
    """Whether two argument values are equal (by ``==``, else by their repr)."""
    try:
        eq = a == b
        if isinstance(eq, bool):
            return eq
    except Exception:  # noqa: BLE001 (arrays and other values without a plain equality)
        pass
    return repr(a) == repr(b)
