"""Box-constrained Levenberg-Marquardt with a fixed iteration budget (jit / vmap / scan friendly).

Solves ``min_x 0.5 * ||r(x)||^2`` subject to ``lower <= x <= upper`` for a residual function
``r: (n,) -> (m,)``. The method is a *projected* Levenberg-Marquardt in the spirit of Bertsekas'
projected Newton method (1982):

1. ``J = dr/dx`` by forward-mode autodiff (``jax.jacfwd``; ``n`` is small, e.g. 28 for the body),
   gradient ``g = J^T r``, Gauss-Newton matrix ``H = J^T J``.
2. The *binding* set: coordinates sitting on a bound whose gradient pushes them outwards
   (``x == lower and g > 0`` or ``x == upper and g < 0``). They are frozen for this step (their
   rows and columns of ``H`` removed), so the step of the free coordinates is not spoilt by
   coordinates that cannot move.
3. Damped step of the free coordinates ``(H_ff + lam * (diag(H_ff) + eps)) dx_f = -g_f``
   (Marquardt scaling, a 28x28 Cholesky solve), then projection ``x' = clip(x + dx, lower, upper)``.
4. Gain-ratio acceptance (Nielsen 1999; Madsen, Nielsen & Tingleff 2004, sec. 3.2): with the
   projected step ``s = x' - x``, the Gauss-Newton model predicts a cost reduction
   ``pred = -(g.s + s.H.s / 2)``; the actual one is ``act = cost - cost'``, ``rho = act / pred``.
   The step is accepted when ``rho > 0`` *or* when the cost did not increase beyond its own
   rounding (``act >= -8 eps cost``): near the optimum a cost difference falls below the cost's
   floating-point resolution once ``|dx| < sqrt(eps) |x|``, and a strict-decrease test then rejects
   every further (correct) step and stalls there. Damping follows Nielsen's rule:
   ``lam *= max(1/3, 1 - (2 rho - 1)^3)`` on acceptance, ``lam *= nu, nu *= 2`` on rejection, and is
   kept within ``[damping_floor, damping_ceiling]`` (so it can neither underflow nor overflow
   float32, whose range ends at 3e38, after any number of rejections). As ``lam`` grows the
   projected step tends to a short projected-gradient step, which decreases the cost unless ``x``
   is a constrained stationary point.
5. ``converged`` means the final ``x`` is a (constrained) minimiser to tolerance, tested at that
   ``x`` (not at the start of the last iteration) by quantities that a stalled run cannot fake:
   the undamped, projected Gauss-Newton step from ``x`` is shorter than
   ``xtol * (1 + |x|_inf)`` (``x`` lies within ``xtol`` of the local Gauss-Newton minimiser), or
   the residual is orthogonal to every free Jacobian column to ``gtol`` (MINPACK's scale-free
   cosine test, ``max_j |J_j . r| / (|J_j| |r|)``), or the residual vanished to rounding. Tests
   on the size of the last *damped* step or cost change are not used: with a large ``lam`` both
   are tiny far from the optimum. A run stopped by its iteration budget short of a minimiser
   reports ``False``.

Why not clipping alone, or a bounded QP per step? Clipping a plain LM step can stall on a bound
(the step keeps pointing outside and is cut to zero); freezing binding coordinates fixes that at
no cost. An exact box-QP per step (as in trust-region reflective) would need an inner iterative
solver, i.e. more work per frame for a problem where few bounds are active at once. ``jaxopt``
(its ``LevenbergMarquardt`` has no bounds; its projected solvers are first-order) is unmaintained
and not used.

Everything is traced except ``iterations``: damping and tolerances can change without recompiling.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
from humar_jax.precision import full_f32


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class LMConfig:
    """Solver settings. ``iterations`` is static (it decides the loop length); the rest are traced."""

    iterations: int = field(default=12, metadata=dict(static=True))
    damping: float = 1e-3  # initial lambda (relative to diag(J^T J))
    damping_floor: float = 1e-9  # lambda never drops below this ...
    damping_ceiling: float = 1e9  # ... nor grows above this (a float32-safe bound)
    diag_floor: float = 1e-9  # added to diag(J^T J) so a coordinate no residual sees stays regular
    xtol: float = 1e-6  # converged: the undamped projected GN step is below xtol * (1 + |x|_inf) ...
    gtol: float = 1e-6  # ... or the cosine between the residual and every free Jacobian column below this


def default_config() -> LMConfig:
    return LMConfig()


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class LMResult:
    """``x (n,)``, ``cost`` (0.5 ||r||^2), ``converged`` bool (see the module docstring, item 5),
    ``damping`` (final lambda), ``grad_norm`` (inf-norm of the projected gradient at ``x``)."""

    x: jax.Array
    cost: jax.Array
    converged: jax.Array
    damping: jax.Array
    grad_norm: jax.Array


def _binding(x, g, lower, upper):
    return ((x <= lower) & (g > 0)) | ((x >= upper) & (g < 0))


@full_f32
def solve_box_lm(
    residual_fn: Callable[[jax.Array], jax.Array] | None,
    x0: jax.Array,
    lower: jax.Array,
    upper: jax.Array,
    config: LMConfig = LMConfig(),
    residual_and_jacobian: Callable[[jax.Array], tuple[jax.Array, jax.Array]] | None = None,
) -> LMResult:
    """Minimise ``0.5 ||residual_fn(x)||^2`` on the box ``[lower, upper]`` from ``x0``.

    Args:
        residual_fn: ``(n,) -> (m,)``, differentiable; close over any data. Its Jacobian is taken
            with ``jax.jacfwd`` unless ``residual_and_jacobian`` is given.
        x0: ``(n,)`` start (clipped into the box first).
        lower, upper: ``(n,)`` bounds; ``-inf`` / ``inf`` for a free coordinate.
        config: :class:`LMConfig`.
        residual_and_jacobian: optional ``x -> (r (m,), J (m, n))`` (e.g. an analytic Jacobian);
            then ``residual_fn`` may be ``None``.
    Returns:
        :class:`LMResult`. Pure and traceable: jit, vmap and ``lax.scan`` over it freely.

    Each iteration evaluates ``(r, J)`` once, at the candidate: on acceptance they are already the
    values at the new point, on rejection the carried ones are kept.
    """
    x0 = jnp.asarray(x0)
    assert x0.ndim == 1, f"x0 must be (n,), got {x0.shape}"
    n = x0.shape[0]
    dtype = x0.dtype
    lower = jnp.broadcast_to(jnp.asarray(lower, dtype), (n,))
    upper = jnp.broadcast_to(jnp.asarray(upper, dtype), (n,))
    if residual_and_jacobian is None:
        def with_aux(x):
            r = residual_fn(x)
            return r, r

        jac = jax.jacfwd(with_aux, has_aux=True)

        def residual_and_jacobian(x):
            J, r = jac(x)
            return r, J

    def cost_of(r):
        return 0.5 * jnp.sum(r * r)

    tiny = jnp.finfo(dtype).tiny
    rounding = 8.0 * jnp.finfo(dtype).eps

    def projected_gradient(x, r, J):
        """``(g, free, pg_inf, cosine)`` at ``x``: the gradient, the non-binding coordinates, the
        inf-norm of the projected gradient and MINPACK's max cosine between ``r`` and ``J``'s free columns."""
        g = J.T @ r
        free = ~_binding(x, g, lower, upper)
        g_free = jnp.where(free, g, 0.0)
        col = jnp.sqrt(jnp.sum(J * J, axis=0))
        rn = jnp.sqrt(jnp.sum(r * r))
        cosine = jnp.max(jnp.abs(g_free) / jnp.maximum(col * rn, tiny))
        return g, free, jnp.max(jnp.abs(g_free)), cosine

    x = jnp.clip(x0, lower, upper)
    r0, J0 = residual_and_jacobian(x)
    lam0 = jnp.clip(jnp.asarray(config.damping, dtype), config.damping_floor, config.damping_ceiling)
    eye = jnp.eye(n, dtype=dtype)

    def damped_step(J, g, free, lam):
        """The free coordinates' step ``(H_ff + lam (diag(H_ff) + floor)) dx_f = -g_f``, 0 elsewhere."""
        H = J.T @ J
        ff = free[:, None] & free[None, :]
        d = jnp.diagonal(H) + config.diag_floor
        A = jnp.where(ff, H, 0.0) + jnp.diag(jnp.where(free, lam * d, 1.0)) + config.diag_floor * eye
        chol = jnp.linalg.cholesky(A)
        dx = jax.scipy.linalg.cho_solve((chol, True), jnp.where(free, -g, 0.0))
        return jnp.where(jnp.isfinite(dx), dx, 0.0)

    def body(carry, _):
        x, r, J, cost, lam, nu = carry
        g, free, _, _ = projected_gradient(x, r, J)
        H = J.T @ J
        dx = damped_step(J, g, free, lam)
        x_c = jnp.clip(x + dx, lower, upper)
        s_step = x_c - x
        r_c, J_c = residual_and_jacobian(x_c)
        cost_c = cost_of(r_c)
        pred = -(g @ s_step + 0.5 * s_step @ (H @ s_step))
        act = cost - cost_c
        rho = act / jnp.where(pred > 0, pred, jnp.inf)
        accept = jnp.isfinite(cost_c) & ((rho > 0) | (act >= -rounding * cost))
        x = jnp.where(accept, x_c, x)
        r = jnp.where(accept, r_c, r)
        J = jnp.where(accept, J_c, J)
        cost = jnp.where(accept, cost_c, cost)
        shrink = jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * jnp.clip(rho, 0.0, 1.0) - 1.0) ** 3)
        lam = jnp.clip(jnp.where(accept, lam * shrink, lam * nu), config.damping_floor, config.damping_ceiling)
        nu = jnp.where(accept, 2.0, jnp.minimum(2.0 * nu, 1024.0))
        return (x, r, J, cost, lam, nu), None

    init = (x, r0, J0, cost_of(r0), lam0, jnp.asarray(2.0, dtype))
    (x, r, J, cost, lam, _), _ = jax.lax.scan(body, init, None, length=config.iterations)
    g, free, pg, cosine = projected_gradient(x, r, J)
    s_gn = jnp.clip(x + damped_step(J, g, free, config.damping_floor), lower, upper) - x
    near_minimiser = jnp.max(jnp.abs(s_gn)) <= config.xtol * (1.0 + jnp.max(jnp.abs(x)))
    zero_residual = cost <= rounding * rounding * jnp.maximum(cost_of(r0), tiny)
    converged = jnp.isfinite(cost) & (near_minimiser | (cosine <= config.gtol) | zero_residual)
    return LMResult(x=x, cost=cost, converged=converged, damping=lam, grad_norm=pg)
