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
4. Accept ``x'`` when the cost decreases (``lam /= 3``), else keep ``x`` (``lam *= 4``). As ``lam``
   grows the projected step tends to projected gradient descent, which decreases the cost for a
   small enough step, so the iteration always makes progress unless at a constrained stationary
   point.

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
    damping_floor: float = 1e-9  # lambda never drops below this
    diag_floor: float = 1e-9  # added to diag(J^T J) so a coordinate no residual sees stays regular
    ftol: float = 1e-6  # converged: last relative cost change (accepted or not) below this ...
    gtol: float = 1e-6  # ... or projected-gradient inf-norm below this


def default_config() -> LMConfig:
    return LMConfig()


@jax.tree_util.register_dataclass
@dataclass(frozen=True)
class LMResult:
    """``x (n,)``, ``cost`` (0.5 ||r||^2), ``converged`` bool, ``damping`` (final lambda),
    ``grad_norm`` (inf-norm of the projected gradient at the start of the last iteration)."""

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

    x = jnp.clip(x0, lower, upper)
    r0, J0 = residual_and_jacobian(x)
    lam0 = jnp.asarray(config.damping, dtype)
    eye = jnp.eye(n, dtype=dtype)

    def body(carry, _):
        x, r, J, cost, lam, _, _ = carry
        g = J.T @ r
        H = J.T @ J
        free = ~_binding(x, g, lower, upper)
        ff = free[:, None] & free[None, :]
        d = jnp.diagonal(H) + config.diag_floor
        A = jnp.where(ff, H, 0.0) + jnp.diag(jnp.where(free, lam * d, 1.0)) + config.diag_floor * eye
        rhs = jnp.where(free, -g, 0.0)
        chol = jnp.linalg.cholesky(A)
        dx = jax.scipy.linalg.cho_solve((chol, True), rhs)
        dx = jnp.where(jnp.isfinite(dx), dx, 0.0)
        x_c = jnp.clip(x + dx, lower, upper)
        r_c, J_c = residual_and_jacobian(x_c)
        cost_c = cost_of(r_c)
        accept = jnp.isfinite(cost_c) & (cost_c < cost)
        change = jnp.abs(cost - cost_c) / jnp.maximum(cost, 1e-30)
        pg = jnp.max(jnp.abs(jnp.where(free, g, 0.0)))
        small = (jnp.isfinite(change) & (change < config.ftol)) | (pg < config.gtol)
        x = jnp.where(accept, x_c, x)
        r = jnp.where(accept, r_c, r)
        J = jnp.where(accept, J_c, J)
        cost = jnp.where(accept, cost_c, cost)
        lam = jnp.where(accept, jnp.maximum(lam / 3.0, config.damping_floor), lam * 4.0)
        return (x, r, J, cost, lam, small, pg), None

    init = (x, r0, J0, cost_of(r0), lam0, jnp.asarray(False), jnp.asarray(jnp.inf, dtype))
    (x, _, _, cost, lam, small, pg), _ = jax.lax.scan(body, init, None, length=config.iterations)
    return LMResult(x=x, cost=cost, converged=small, damping=lam, grad_norm=pg)
