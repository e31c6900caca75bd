"""Constrained policy optimization (Achiam et al., 2017): the solver pieces, written out.

One CPO step solves, around the current parameters,

    max_x  g.x   subject to   c + b.x <= 0   and   x.H.x / 2 <= delta

with g the reward-surrogate gradient, b the cost-surrogate gradient, H the Fisher matrix
(through Fisher-vector products), c = J_C - limit the constraint's current value (here in cost
per step, the same units as the per-step cost surrogate, so no division by an episode length)
and delta the KL trust region. With v = H^-1 g, w = H^-1 b, q = g.v, r = b.v (= g.w),
s = b.w, the Lagrangian's stationary point is x = (v - nu w) / lam, and the dual is

    D(lam, nu) = q / (2 lam) - nu r / lam + nu^2 s / (2 lam) - nu c + lam delta,

minimized over lam, nu >= 0: nu = max(0, (lam c + r) / s), and on the branch nu > 0
D = (A / lam + B lam) / 2 - r c / s with A = q - r^2 / s, B = 2 delta - c^2 / s; on nu = 0,
D = q / (2 lam) + lam delta. Signs are derived here from the Lagrangian (the published codes
disagree on r's); ``tests/test_train_lowlevel.py`` checks the whole step against the same
problem solved by ``scipy.optimize``. When no step satisfies both constraints (c > 0, B < 0),
the recovery step moves purely down the cost: x = -sqrt(2 delta / s) w.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import torch

EPS = 1e-8


def conjugate_gradient(
    Avp: Callable[[torch.Tensor], torch.Tensor], b: torch.Tensor, iters: int, tol: float = 1e-10
) -> torch.Tensor:
    """Approximately solve A x = b for symmetric positive definite A given by products."""
    x = torch.zeros_like(b)
    r = b.clone()
    p = b.clone()
    rr = torch.dot(r, r)
    for _ in range(iters):
        Ap = Avp(p)
        alpha = rr / (torch.dot(p, Ap) + EPS)
        x += alpha * p
        r -= alpha * Ap
        rr_new = torch.dot(r, r)
        if rr_new < tol:
            break
        p = r + (rr_new / rr) * p
        rr = rr_new
    return x


@dataclass(frozen=True)
class Dual:
    """The dual solution: multipliers and which case of the problem applied.

    case 4: no usable cost gradient and feasible, plain trust-region step; 3: feasible and the
    constraint cannot bind within the trust region; 2: feasible, constraint may bind; 1:
    infeasible but recoverable within the trust region; 0: infeasible, recovery step."""

    lam: float
    nu: float
    case: int


def solve_dual(q: float, r: float, s: float, c: float, delta: float) -> Dual:
    """Minimize the CPO dual (module docstring) over lam > 0, nu >= 0."""
    if s <= EPS:  # no cost gradient to speak of
        if c < 0:
            return Dual(math.sqrt(q / (2 * delta)), 0.0, 4)
        return Dual(0.0, 0.0, 0)
    A = q - r * r / s
    B = 2 * delta - c * c / s
    if c < 0 and B < 0:
        return Dual(math.sqrt(q / (2 * delta)), 0.0, 3)
    if c >= 0 and B < 0:
        return Dual(0.0, math.sqrt(2 * delta / s), 0)
    case = 2 if c < 0 else 1
    # nu > 0 needs lam c + r > 0: lam < -r/c when c < 0, lam > -r/c when c > 0.
    if abs(c) < EPS:
        la, lb = ((0.0, math.inf), (0.0, 0.0)) if r > 0 else ((0.0, 0.0), (0.0, math.inf))
    elif c < 0:
        la, lb = (0.0, max(0.0, -r / c)), (max(0.0, -r / c), math.inf)
    else:
        la, lb = (max(0.0, -r / c), math.inf), (0.0, max(0.0, -r / c))

    def proj(x: float, lo_hi: tuple[float, float]) -> float:
        return max(lo_hi[0], min(lo_hi[1], x))

    lam_a = proj(math.sqrt(max(A, 0.0) / max(B, EPS)), la)
    lam_b = proj(math.sqrt(q / (2 * delta)), lb)

    def d_a(lam: float) -> float:
        return 0.5 * (A / (lam + EPS) + B * lam) - r * c / s

    def d_b(lam: float) -> float:
        return 0.5 * (q / (lam + EPS) + 2 * delta * lam)

    candidates = [(d_a(lam_a), lam_a)] if la[1] > la[0] else []
    if lb[1] > lb[0]:
        candidates.append((d_b(lam_b), lam_b))
    _, lam = min(candidates)
    nu = max(0.0, (lam * c + r) / (s + EPS))
    return Dual(lam, nu, case)


def step_direction(v: torch.Tensor, w: torch.Tensor, dual: Dual) -> torch.Tensor:
    """The full CPO step x from v = H^-1 g, w = H^-1 b and the dual solution."""
    if dual.case == 0:
        return -dual.nu * w
    return (v - dual.nu * w) / (dual.lam + EPS)


def subspace_step(
    a: tuple[float, float],
    e: tuple[float, float],
    M: tuple[tuple[float, float], tuple[float, float]],
    c: float,
    delta: float,
) -> tuple[float, float, int]:
    """The CPO problem restricted to steps x = alpha v + beta w, solved exactly.

    max a.z  subject to  c + e.z <= 0  and  z.M.z / 2 <= delta,  z = (alpha, beta),

    with a = (g.v, g.w) and e = (b.v, b.w) the steps' first-order reward and cost changes and
    M the Gram matrix of (v, w) under H. With the same batch's g and b throughout (a = (q, r),
    e = (r, s), M = [[q, r], [r, s]]) this is the full problem of the module docstring, whose
    solution lies in that plane; the point of the plane form is that a and e may come from
    other estimates than M (split-batch ones, :func:`cross_estimates`). Whitened by M's
    Cholesky factor it is a disc and a half-plane: the disc's best point if it is feasible,
    else the better end of the chord the constraint cuts, else (infeasible) the disc's
    lowest-cost point. Returns (alpha, beta, case), the cases as :class:`Dual`'s."""
    m = torch.tensor(M, dtype=torch.float64)
    m = m + EPS * torch.eye(2, dtype=torch.float64) * max(1.0, float(m.diagonal().abs().max()))
    L = torch.linalg.cholesky(m)
    at = torch.linalg.solve_triangular(
        L, torch.tensor(a, dtype=torch.float64)[:, None], upper=False
    )
    et = torch.linalg.solve_triangular(
        L, torch.tensor(e, dtype=torch.float64)[:, None], upper=False
    )
    at, et = at[:, 0], et[:, 0]
    radius = math.sqrt(2 * delta)
    na, ne = float(at.norm()), float(et.norm())
    best = at * (radius / max(na, EPS))
    if ne <= EPS:  # no cost gradient to speak of
        y, case = (best, 4) if c < 0 else (torch.zeros(2, dtype=torch.float64), 0)
    elif abs(c) / ne >= radius:  # the constraint's line misses the trust region
        y, case = (best, 3) if c < 0 else (-et * (radius / ne), 0)
    elif c + float(et @ best) <= 0:
        y, case = best, (2 if c < 0 else 1)
    else:
        y0 = -c * et / ne**2
        u = torch.stack([-et[1], et[0]]) / ne
        h = math.sqrt(max(radius**2 - float(y0 @ y0), 0.0))
        ends = (y0 + h * u, y0 - h * u)
        y = max(ends, key=lambda p: float(at @ p))
        case = 2 if c < 0 else 1
    z = torch.linalg.solve_triangular(L.T, y[:, None], upper=True)[:, 0]
    return float(z[0]), float(z[1]), case


def cross_estimates(
    xs: tuple[torch.Tensor, torch.Tensor], ys: tuple[torch.Tensor, torch.Tensor]
) -> float:
    """An estimate of x.y for two population means x, y from two independent halves of a batch:
    (x_A.y_B + x_B.y_A) / 2. The same-batch product x.y of full-batch means also sums each
    sample's own x_i.y_i, a bias of about tr(Cov(x_i, y_i)) / N that in a network's parameter
    space (dimension much larger than the batch) dwarfs the signal."""
    return 0.5 * float(torch.dot(xs[0], ys[1]) + torch.dot(xs[1], ys[0]))
