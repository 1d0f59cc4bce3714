"""Consistent initial conditions: the corrector, velocity projection, q̈₀ and λ₀.

The source's corrector projects the placed positions onto h(q) = 0; this project
also projects the velocities onto B q̇ = 0 (physics.md §4, "Start").
"""

from __future__ import annotations

import numpy as np

from ..equations.compiled import CompiledSystem
from ..model.model import ModelError
from .hht import SingularSystemError


class CorrectorError(ModelError):
    """The initial positions could not be projected onto h(q) = 0 (a placing error)."""


def correct_positions(cs: CompiledSystem, z: np.ndarray, p: np.ndarray, rows: np.ndarray,
                      tol: float = 1e-12, max_iter: int = 50) -> tuple[np.ndarray, float]:
    """Minimum-norm Newton projection of z onto h_rows(z) = 0. Returns (z, |h|∞)."""
    z = z.astype(float).copy()
    zero = np.zeros(cs.n)
    lam = np.zeros(cs.m)
    res = 0.0
    for _ in range(max_iter):
        cs.evaluate(z, zero, zero, lam, p)
        hr = cs.h[rows]
        res = float(np.abs(hr).max(initial=0.0))
        if res <= tol:
            return z, res
        Br = cs.B[rows]
        dz, *_ = np.linalg.lstsq(Br, -hr, rcond=None)
        z += dz
        if not np.all(np.isfinite(z)):
            break
    worst = rows[int(np.argmax(np.abs(cs.h[rows])))] if len(rows) else -1
    label = cs.rows[worst][0] if worst >= 0 else "?"
    raise CorrectorError(
        f"{cs.model.source}: placing: the corrector could not satisfy the constraints from the placed positions "
        f"(|h| = {res:.3g} after {max_iter} iterations, worst row {label}); check the placing angles and lengths"
    )


def project_velocities(cs: CompiledSystem, z: np.ndarray, qd_guess: np.ndarray, mask: np.ndarray,
                       p: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """ż closest to the prescribed absolute rates (``mask``) with B ż = 0.

    Minimises ``Σ_prescribed (Φż − q̇_guess)² + ε |ż|²`` subject to B ż = 0.
    """
    Phi = cs.phi_jacobian(z, p)
    zero = np.zeros(cs.n)
    cs.evaluate(z, zero, zero, np.zeros(cs.m), p)
    Br = cs.B[rows]
    W = mask.astype(float)
    A = Phi.T @ (W[:, None] * Phi) + 1e-9 * np.eye(cs.n)
    b = Phi.T @ (W * qd_guess)
    na = len(rows)
    K = np.zeros((cs.n + na, cs.n + na))
    K[:cs.n, :cs.n] = A
    K[:cs.n, cs.n:] = Br.T
    K[cs.n:, :cs.n] = Br
    sol, *_ = np.linalg.lstsq(K, np.concatenate([b, np.zeros(na)]), rcond=None)
    return sol[:cs.n]


def _solve_saddle(cs: CompiledSystem, K: np.ndarray, rhs: np.ndarray, rows: np.ndarray, what: str) -> np.ndarray:
    """``K⁻¹ rhs`` for the saddle-point matrix ``[M Bᵀ; B 0]`` of the rows in force; a
    singular ``K`` raises :class:`SingularSystemError` naming the coordinates of its null
    space and the elements that carry them."""
    try:
        return np.linalg.solve(K, rhs)
    except np.linalg.LinAlgError:
        pass
    _, sv, vt = np.linalg.svd(K)
    null = np.abs(vt[-1][:cs.n])
    coords = [cs.z_names[k] for k in np.flatnonzero(null > 0.1 * null.max(initial=0.0))] if null.max(initial=0) else []
    nodes = {c.rsplit(".", 1)[0] for c in coords}
    elements = [el.name for el in cs.model.elements if set(el.nodes) & nodes and {"m", "J"} & set(el.PARAMS)]
    active = sorted({cs.rows[r][2] for r in rows if cs.rows[r][1] != "perm"})
    raise SingularSystemError(f"{cs.model.source}: {what}", coords, elements, active)


def consistent_accelerations(cs: CompiledSystem, z: np.ndarray, zd: np.ndarray, p: np.ndarray,
                             rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """q̈ and λ from ``[M Bᵀ; B 0][q̈; λ] = [−f; −Ḃq̇]`` (λ zero on inactive rows)."""
    n = cs.n
    zero = np.zeros(n)
    lam0 = np.zeros(cs.m)
    na = len(rows)
    gamma = np.zeros(na)
    if na:
        # Ḃż by a central difference of B along ż
        eps = 1e-6 / max(1.0, float(np.abs(zd).max(initial=0.0)))
        cs.evaluate(z + eps * zd, zero, zero, lam0, p)
        Bp = cs.B[rows].copy()
        cs.evaluate(z - eps * zd, zero, zero, lam0, p)
        Bm = cs.B[rows].copy()
        gamma = ((Bp - Bm) / (2 * eps)) @ zd
    cs.evaluate(z, zd, zero, lam0, p)
    M, f = cs.M.copy(), cs.f.copy()
    Br = cs.B[rows].copy()
    K = np.zeros((n + na, n + na))
    K[:n, :n] = M
    K[:n, n:] = Br.T
    K[n:, :n] = Br
    sol = _solve_saddle(cs, K, np.concatenate([-f, -gamma]), rows, "the accelerations of a state")
    lam = np.zeros(cs.m)
    lam[rows] = sol[n:]
    return sol[:n], lam


def plastic_impact(cs: CompiledSystem, z: np.ndarray, zd_minus: np.ndarray, p: np.ndarray,
                   rows: np.ndarray, extra_B: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Perfectly plastic impact over the active rows (physics.md §6):
    ``[M Bᵀ; B 0][q̇⁺; Λ] = [M q̇⁻; 0]``. ``extra_B`` adds velocity rows that hold
    during the impact only (engaged penalty stops). Returns (q̇⁺, Λ [N·s])."""
    n = cs.n
    zero = np.zeros(n)
    cs.evaluate(z, zero, zero, np.zeros(cs.m), p)
    M = cs.M.copy()
    Br = cs.B[rows].copy()
    if extra_B is not None and len(extra_B):
        Br = np.vstack([Br, extra_B])
    na = Br.shape[0]
    K = np.zeros((n + na, n + na))
    K[:n, :n] = M
    K[:n, n:] = Br.T
    K[n:, :n] = Br
    sol = _solve_saddle(cs, K, np.concatenate([M @ zd_minus, np.zeros(na)]), rows, "an impact")
    return sol[:n], sol[n:]

