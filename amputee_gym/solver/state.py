"""The simulation state: the only thing a step changes (MuJoCo's mjData idea)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class EnergyLedger:
    """Running energy bookkeeping [J] (physics.md §4)."""

    E0: float = 0.0  # T + V at the start
    dissipated: float = 0.0  # ∫ q̇ᵀ (∂D/∂q̇)ᵀ dt, dampers, friction, penalty dampers
    actuator_work: float = 0.0  # ∫ Q_ncᵀ q̇ dt
    impact_loss: float = 0.0  # Σ ΔT at impacts
    #: energy ½ K H² left in penalty springs that (4.17) switches off while still
    #: compressed: the penalty method loses it, so the ledger books it
    penalty_release: float = 0.0
    #: of ``dissipated``, the work taken by the O elements' hydraulic damping
    hydraulic: float = 0.0
    #: positive actuator work, step by step (negative work is not refunded)
    positive_actuator_work: float = 0.0
    #: the work taken by the contacts' tangential forces: sliding friction, and the
    #: friction anchors' springs and dampers while they stick (booked as power, step by step)
    friction: float = 0.0
    #: positive work of each named actuator (``CompiledSystem.work_names``), step by step
    positive_work: tuple[float, ...] = ()
    #: the muscles' metabolic energy (Umberger et al. 2003/2010), step by step; not part of
    #: the mechanical balance
    metabolic: float = 0.0

    def copy(self) -> "EnergyLedger":
        return EnergyLedger(self.E0, self.dissipated, self.actuator_work, self.impact_loss, self.penalty_release,
                            self.hydraulic, self.positive_actuator_work, self.friction, self.positive_work,
                            self.metabolic)

    @property
    def losses(self) -> float:
        """Everything that left the mechanical energy [J]: dissipation, impacts,
        releases, friction."""
        return self.dissipated + self.impact_loss + self.penalty_release + self.friction


@dataclass(frozen=True)
class ContactBookkeeping:
    """The hybrid walker's discrete state, which the event logic reads and writes.

    ``armed``: the released feet that have risen above ``Model.arm_height`` and may
    strike again; ``last_stance_x`` [m]: where the last stance foot was pinned, the
    reference for ``Model.min_step_length`` while no foot is pinned; ``scuffs``: swing
    feet that dipped below the ground without a heel strike, counted since the start.
    Immutable, so states share it safely (Drake keeps such data as discrete and
    abstract state in its ``Context``)."""

    armed: frozenset[str] = frozenset()
    last_stance_x: float = -np.inf
    scuffs: int = 0


@dataclass
class State:
    """Everything a step depends on: q (as z), q̇, q̈, λ, t, the active constraint set,
    the runtime parameters, the energy ledger and the contact bookkeeping.

    ``z`` [m, rad], ``zd`` [m/s, rad/s], ``zdd`` [m/s², rad/s²]; ``lam`` holds one
    multiplier per constraint row (0 for inactive rows); ``t`` [s]. ``active`` names
    the active foot pins / fixin blocks and unilateral constraints. ``p`` is the
    runtime parameter vector (gravity, pin targets, penalty flags, damping, actuator
    values), so that a saved state replays exactly. ``contact`` is the walker's
    discrete event state (:class:`ContactBookkeeping`).

    ``forces`` and ``aux`` are a declared cache of the compiled kernels' outputs at this
    state (``forces``: ((f + Bᵀλ) [N, N·m], M); ``aux``: the dictionary of
    :meth:`CompiledSystem.aux`). Either may be None, and is then evaluated when needed.
    They depend on ``p``: change parameters with :meth:`Simulator.set_params`, which
    drops them. :meth:`copy` leaves the cache behind.
    """

    t: float
    z: np.ndarray
    zd: np.ndarray
    zdd: np.ndarray
    lam: np.ndarray
    p: np.ndarray
    active: frozenset[str] = frozenset()
    energy: EnergyLedger = field(default_factory=EnergyLedger)
    steps: int = 0
    contact: ContactBookkeeping = field(default_factory=ContactBookkeeping)
    #: a controller's own state inside the step (its delay line and phases: the reflex
    #: person's, ``control/reflex.py``), or None
    neural: np.ndarray | None = field(default=None, repr=False, compare=False)
    forces: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False, compare=False)
    aux: dict[str, Any] | None = field(default=None, repr=False, compare=False)

    def copy(self) -> "State":
        """A deep copy of the state, without the cache."""
        return State(self.t, self.z.copy(), self.zd.copy(), self.zdd.copy(), self.lam.copy(), self.p.copy(),
                     frozenset(self.active), self.energy.copy(), self.steps, self.contact,
                     None if self.neural is None else self.neural.copy())

    def clear_cache(self) -> None:
        """Drop the cached kernel outputs (after a change of ``p``)."""
        self.forces = None
        self.aux = None

    def save(self, path: str | Path) -> None:
        """Write the state to an ``.npz`` file (without the cache)."""
        e = self.energy
        c = self.contact
        np.savez(path, t=self.t, z=self.z, zd=self.zd, zdd=self.zdd, lam=self.lam, p=self.p,
                 active=np.array(sorted(self.active), dtype=str), steps=self.steps,
                 energy=np.array([e.E0, e.dissipated, e.actuator_work, e.impact_loss, e.penalty_release,
                                  e.hydraulic, e.positive_actuator_work, e.friction, e.metabolic]),
                 positive_work=np.array(e.positive_work, dtype=float),
                 armed=np.array(sorted(c.armed), dtype=str), last_stance_x=c.last_stance_x, scuffs=c.scuffs,
                 **({} if self.neural is None else {"neural": self.neural}))

    @classmethod
    def load(cls, path: str | Path) -> "State":
        """Read a state written by :meth:`save`."""
        with np.load(path, allow_pickle=False) as d:
            en = d["energy"]
            positive_work = tuple(float(x) for x in d["positive_work"]) if "positive_work" in d else ()
            contact = ContactBookkeeping(frozenset(str(a) for a in d["armed"]), float(d["last_stance_x"]),
                                         int(d["scuffs"]))
            return cls(float(d["t"]), d["z"].copy(), d["zd"].copy(), d["zdd"].copy(), d["lam"].copy(),
                       d["p"].copy(), frozenset(str(a) for a in d["active"]),
                       EnergyLedger(*[float(x) for x in en[:8]], positive_work=positive_work,
                                    metabolic=float(en[8]) if len(en) > 8 else 0.0), int(d["steps"]), contact,
                       d["neural"].copy() if "neural" in d else None)
