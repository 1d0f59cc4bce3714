"""Values read after every solver step: what a gait lab measures between events.

A :class:`StepSamples` names channels, each an entry of the kernels' raw aux vector
(absolute q and q̇, the energies and powers, the unilateral functions; see
:class:`~amputee_gym.equations.compiled.AuxLayout`) or a constraint multiplier λ. Set
on :attr:`Simulator.samples <amputee_gym.solver.simulator.Simulator.samples>`, it gets
one row per committed solver step: from the compiled runs (``hht_step.c::hht_run``
copies the channels after each step it commits) and from the event logic's sub-steps
(the state each sub-step ends in, after its event). Recording only reads: a run with
samples is the same, bit for bit, as one without (``tests/test_gait_lab.py``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .state import State


def aux_channel(cs: Any, kind: str, node: str, coord: str) -> int:
    """The channel index of ``node``'s ``coord`` in the aux vector: ``kind`` ``"q"``
    (position [m] or angle [rad]) or ``"qd"`` (its rate)."""
    if kind not in ("q", "qd"):
        raise ValueError(f"aux channel kind {kind!r}; valid: 'q' (positions) or 'qd' (rates)")
    i = cs.index(node, coord)
    return i if kind == "q" else cs.aux_layout.nq + i


def multiplier_channel(cs: Any, row: int) -> int:
    """The channel index of the multiplier λ of constraint row ``row``."""
    if not 0 <= row < cs.m:
        raise ValueError(f"constraint row {row} out of range; the model has {cs.m} rows")
    return cs.aux_layout.size + row


class StepSamples:
    """Named channels sampled after each solver step, with the step's end time [s].

    ``channels`` maps a name to an index of the concatenation [raw aux, λ]
    (:func:`aux_channel`, :func:`multiplier_channel`)."""

    def __init__(self, cs: Any, channels: dict[str, int], params: np.ndarray | list[int] | None = None):
        n_aux = cs.aux_layout.size
        for name, k in channels.items():
            if not 0 <= int(k) < n_aux + cs.m:
                raise ValueError(f"channel {name!r} = {k} out of range [0, {n_aux + cs.m})")
        self.names = tuple(channels)
        #: the channels' indices, as hht_run reads them
        self.rec = np.array([int(k) for k in channels.values()], dtype=np.int32)
        self._n_aux = n_aux
        self._aux_sel = np.array([k for k in self.rec if k < n_aux], dtype=np.intp)
        self._is_aux = self.rec < n_aux
        self._lam_sel = np.array([k - n_aux for k in self.rec if k >= n_aux], dtype=np.intp)
        self._scratch = np.zeros((0, len(self.rec)))
        self._t: list[np.ndarray] = []
        self._rows: list[np.ndarray] = []
        self._n = 0
        self._cs = cs
        #: runtime parameters kept with each sample (those a step changes: the muscles'
        #: states), as indices of ``p``; taken by :meth:`take_state` only, the path a model
        #: whose parameters change at every step takes (``Simulator.advance``)
        self.params = np.zeros(0, dtype=np.intp) if params is None else np.asarray(params, dtype=np.intp)
        if len(self.params) and not (0 <= self.params.min() and self.params.max() < len(cs.param_names)):
            raise ValueError(f"sampled parameters {self.params.tolist()} out of range [0, {len(cs.param_names)})")
        self._p_rows: list[np.ndarray] = []

    def scratch(self, n_steps: int) -> np.ndarray:
        """A buffer of at least ``n_steps`` rows for a compiled run to write into."""
        if self._scratch.shape[0] < n_steps:
            self._scratch = np.zeros((max(n_steps, 2 * self._scratch.shape[0]), len(self.rec)))
        return self._scratch

    def take(self, t: np.ndarray | list[float], rows: np.ndarray) -> None:
        """Keep ``rows`` (one per step, channels in order) at end times ``t`` [s] (copied)."""
        if len(self.params):
            raise RuntimeError("samples that keep parameters are taken state by state (take_state)")
        self._t.append(np.array(t, dtype=float))
        self._rows.append(np.array(rows, dtype=float).reshape(len(self._t[-1]), len(self.rec)))
        self._n += len(self._t[-1])

    def take_state(self, s: State) -> None:
        """Keep the channels of state ``s`` (its cached aux when it has one)."""
        raw = s.aux.get("raw") if s.aux is not None else None
        if raw is None:  # evaluated here, and not cached: the state is left as it is
            raw = self._cs.aux(s.z, s.zd, s.p)["raw"]
        row = np.empty(len(self.rec))
        row[self._is_aux] = raw[self._aux_sel]
        row[~self._is_aux] = s.lam[self._lam_sel]
        self._t.append(np.array([s.t]))
        self._rows.append(row[None, :])
        if len(self.params):
            self._p_rows.append(np.asarray(s.p, dtype=float)[self.params][None, :])
        self._n += 1

    def clear(self) -> None:
        """Forget the samples taken (a new run)."""
        self._t, self._rows, self._p_rows = [], [], []
        self._n = 0

    def param_values(self) -> np.ndarray:
        """The kept parameters (:attr:`params`), one row per sample."""
        if not self._p_rows:
            return np.zeros((0, len(self.params)))
        rows = np.concatenate(self._p_rows, axis=0)
        self._p_rows = [rows]
        return rows

    def __len__(self) -> int:
        return self._n

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(end times [s] of the steps, {channel name: its values, one per step})."""
        if not self._t:
            return np.zeros(0), {n: np.zeros(0) for n in self.names}
        t = np.concatenate(self._t)
        rows = np.concatenate(self._rows, axis=0)
        self._t, self._rows = [t], [rows]
        return t, {n: rows[:, j] for j, n in enumerate(self.names)}
