"""Self-paced curriculum (SPDL) over the adversary's temperature: a Gamma distribution (eq. 2).

The paper's equation 2,

    min_w KL(p_w || mu)  s.t.  E_{p_w}[J(alpha)] >= xi,  KL(p_w || p_w') <= eps,

with p_w = Gamma(shape k, rate b) over alpha > 0, target mu = Gamma(1, 1e3) read as shape 1 and
rate 1000 (mean 1e-3, nearly rational; the paper gives no parametrisation: docs/deviations.md),
solved as self-paced RL solves it: the expectation is importance-sampled from buffered (alpha_i, J_i) pairs drawn from the
current distribution. The parameters are searched in log space whitened by the Gamma's Fisher
information, where the trust region is close to a disc: a dense grid over it, then scipy's SLSQP
with analytic gradients from its best feasible points; a failed solve is accepted only if it is
feasible and improves the objective (scalars compared; the QARL code compared a (value,
gradient) tuple).
"""
from __future__ import annotations

import dataclasses
from typing import Any, Callable, Literal

import numpy as np
from scipy import optimize, special, stats

from foundation.config import require


@dataclasses.dataclass(frozen=True)
class SPDLConfig:
    """The Gamma curriculum over the adversary's temperature."""

    init_shape: float = 50.0
    """Initial shape k (QARL's 50)."""
    init_rate: float = 50.0
    """Initial rate: mean temperature init_shape / init_rate = 1, like RARL's and SAC's initial
    alpha. Chosen over QARL's 1000 (mean 0.05), which on Table 5's reward scale is already nearly
    rational, against the paper's "we start ... with a highly random adversary" (the ablation:
    docs/reproduction.md)."""
    target_shape: float = 1.0
    """Target mu = Gamma(1, 1e3): shape 1."""
    target_rate: float = 1000.0
    """Target rate 1000 (mean 1e-3)."""
    eps: float = 0.5
    """Trust region: KL(p_new || p_old) <= eps per update (QARL's 0.5)."""
    xi: float | None = None
    """Performance threshold on the protagonist's expected discounted return. None: unset, to be
    set from the run's environment before the curriculum starts
    (:meth:`hiqarl.adversarial_training.AdversarialTrainConfig.resolved`)."""
    learn_rate: bool = True
    """Optimise the rate as well as the shape (the paper's w = <k, theta>); QARL fixes it."""
    buffer_size: int = 30
    """(alpha, J) pairs collected before each update (QARL's 30)."""
    before_threshold: Literal["freeze", "maximize_performance"] = "freeze"
    """Until xi is first reached: keep the distribution (QARL) or maximise the importance-sampled
    performance inside the trust region (the SPDL authors)."""

    def validate(self) -> None:
        for name in ("init_shape", "init_rate", "target_shape", "target_rate"):
            value = getattr(self, name)
            require(np.isfinite(value) and value > 0, f"{name}={value} must be a positive number")
        require(np.isfinite(self.eps) and self.eps > 0, f"eps={self.eps} must be > 0")
        require(self.xi is None or (isinstance(self.xi, (int, float)) and np.isfinite(self.xi)),
                f"xi={self.xi!r} must be a finite number")
        require(self.buffer_size >= 2, f"buffer_size={self.buffer_size} must be >= 2")


N_STARTS = 4
"""Starting points of each solve of eq. 2: the best feasible grid points, apart from each other."""
START_SEPARATION = 0.25
"""Least distance between two starting points, as a fraction of the whitened trust region's
radius sqrt(2 eps)."""
GRID_ANGLES = 128
"""Directions of the polar grid over the whitened trust region (two for the shape alone)."""
GRID_RADII = 32
"""Radii per direction of that grid (four times as many on the shape's line)."""


# ---------------------------------------------------------------------- Gamma algebra
def gamma_logpdf(alpha: np.ndarray, shape: float, rate: float) -> np.ndarray:
    """log Gamma(alpha; shape, rate), written out in the shape/rate form whose derivatives the
    importance-sampled gradient of ``update`` uses. It equals ``scipy.stats.gamma.logpdf(alpha,
    shape, scale=1 / rate)`` to ~1e-13 but not bit for bit (scipy evaluates it at alpha * rate):
    scipy's would move the curriculum's updates by 1e-14 to 1e-9 (relative) and so change a run."""
    alpha = np.asarray(alpha, dtype=np.float64)
    return shape * np.log(rate) - special.gammaln(shape) + (shape - 1) * np.log(alpha) - rate * alpha


def gamma_kl(a1: float, b1: float, a2: float, b2: float) -> float:
    """KL(Gamma(a1, b1) || Gamma(a2, b2)), shape/rate."""
    return float(_gamma_kl(a1, b1, a2, b2))


def _gamma_kl(a1, b1, a2, b2):
    """``gamma_kl`` elementwise over arrays (the update's grid)."""
    return (a2 * np.log(b1 / b2) + special.gammaln(a2) - special.gammaln(a1)
            + (a1 - a2) * special.digamma(a1) + (b2 - b1) * a1 / b1)


def gamma_kl_grad(a1: float, b1: float, a2: float, b2: float) -> np.ndarray:
    """d KL(Gamma(a1, b1) || Gamma(a2, b2)) / d(a1, b1)."""
    return np.array([(a1 - a2) * special.polygamma(1, a1) + (b2 - b1) / b1,
                     a2 / b1 - a1 * b2 / b1 ** 2])


class GammaCurriculum:
    """``sample`` temperatures, ``add`` (alpha, J) pairs, ``update`` by eq. 2, ``state_dict``."""

    def __init__(self, cfg: SPDLConfig, seed: int = 0):
        cfg.validate()
        self.cfg = cfg
        self.shape, self.rate = float(cfg.init_shape), float(cfg.init_rate)
        self.rng = np.random.default_rng(seed)
        self.alphas: list[float] = []
        self.returns: list[float] = []
        self.threshold_reached = False
        self.n_updates = 0

    # ------------------------------------------------------------------ use
    @property
    def mean(self) -> float:
        return self.shape / self.rate

    def sample(self, n: int = 1) -> np.ndarray:
        """Temperatures alpha ~ Gamma(shape, rate) (always > 0), drawn from the curriculum's
        generator: the same numbers as ``rng.gamma(shape, 1 / rate, n)``."""
        draws = stats.gamma.rvs(self.shape, scale=1.0 / self.rate, size=n, random_state=self.rng)
        return np.maximum(draws, 1e-12)

    def add(self, alpha: float, J: float) -> None:
        if not (np.isfinite(alpha) and alpha > 0):
            raise ValueError(f"temperature alpha={alpha} must be a positive number")
        if not np.isfinite(J):
            raise ValueError(f"return J={J} must be a finite number")
        self.alphas.append(float(alpha))
        self.returns.append(float(J))

    @property
    def ready(self) -> bool:
        return len(self.alphas) >= self.cfg.buffer_size

    def kl_to_target(self, shape: float | None = None, rate: float | None = None) -> float:
        return gamma_kl(self.shape if shape is None else shape, self.rate if rate is None else rate,
                        self.cfg.target_shape, self.cfg.target_rate)

    # ------------------------------------------------------------------ the update (eq. 2)
    def update(self) -> dict[str, Any]:
        """Solve eq. 2 on the buffered pairs, clear the buffer; returns what happened.

        The search runs in log-parameters x = (log shape, log rate) whitened by the Gamma's Fisher
        information F at the old parameters, x = x_old + A z with A^T F A = I, where
        KL(p_x || p_old) ~= |z|^2 / 2: there the trust region is close to a disc of radius
        sqrt(2 eps), whereas in x it is a thin ellipse along the diagonal (the mean shape / rate
        barely moves while the shape may change several-fold), which a square grid samples with a
        few points across and a local solver crosses in many short steps. A polar grid over the
        disc (``_trust_region_grid``) is evaluated all at once; the best feasible points, apart
        from each other so that separate basins each get one, start SLSQP; the best feasible
        point among the grid and the polished answers is kept, so an update is never worse than
        the grid and never leaves the feasible set."""
        cfg = self.cfg
        if cfg.xi is None:
            raise ValueError("the curriculum's threshold xi is unset: give spdl.xi, or resolve "
                             "the run's config (AdversarialTrainConfig.resolved)")
        alphas, returns = np.array(self.alphas), np.array(self.returns)
        self.alphas, self.returns = [], []
        old = (self.shape, self.rate)
        log_p_old = gamma_logpdf(alphas, *old)
        j_old = float(np.mean(returns))  # the importance weights are 1 at p = p_old
        info = {"expected_return": j_old, "status": "", "kl_step": 0.0}
        if j_old >= cfg.xi:
            self.threshold_reached = True
        elif self.threshold_reached or cfg.before_threshold == "freeze":
            info.update({"status": "below threshold: no update", "is_return": j_old,
                         "ess": float(len(alphas)), "performance_active": True,
                         "trust_active": False, "starts": 0})
            return self._finish(info)

        x_old = np.log(np.array(old))
        whiten = _fisher_whitening(old[0], cfg.learn_rate)  # x = x_old + whiten @ z
        target = (cfg.target_shape, cfg.target_rate)
        minimise_kl = self.threshold_reached  # else before_threshold == "maximize_performance"

        def params(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            x = x_old + np.atleast_2d(z) @ whiten.T
            rate = np.exp(x[:, 1]) if cfg.learn_rate else np.full(len(x), old[1])  # exactly
            return np.exp(x[:, 0]), rate

        def values(z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            """(objective, KL to the old distribution, importance-sampled J) at the rows of z."""
            a, b = params(z)
            with np.errstate(all="ignore"):
                w = np.exp(gamma_logpdf(alphas, a[:, None], b[:, None]) - log_p_old)
                perf = np.mean(w * returns, axis=1)
                objective = _gamma_kl(a, b, *target) if minimise_kl else -perf
                return objective, _gamma_kl(a, b, *old), perf

        def in_z(z: np.ndarray, grad_ab: np.ndarray) -> np.ndarray:
            a, b = params(z)
            return whiten.T @ (grad_ab * np.array([a[0], b[0]]))  # d/dz via d/d log-params

        def perf_grad(z: np.ndarray) -> np.ndarray:
            a, b = (float(p[0]) for p in params(z))
            w = np.exp(gamma_logpdf(alphas, a, b) - log_p_old)
            d_a = np.log(b) - special.digamma(a) + np.log(alphas)
            d_b = a / b - alphas
            return in_z(z, np.array([np.mean(w * returns * d_a), np.mean(w * returns * d_b)]))

        def kl_grad(z: np.ndarray, other: tuple[float, float]) -> np.ndarray:
            a, b = (float(p[0]) for p in params(z))
            return in_z(z, gamma_kl_grad(a, b, *other))

        def feasible(objective, kl_old, perf) -> np.ndarray:
            """Exactly, no tolerance: a tolerance would rank a point just outside a constraint
            above the optimum on it."""
            ok = np.isfinite(objective) & np.isfinite(perf) & (kl_old <= cfg.eps)
            return ok & (perf >= cfg.xi) if minimise_kl else ok

        grid = _trust_region_grid(lambda z: values(z)[1], cfg.eps, whiten.shape[1])
        f_grid, kl_grid, perf_grid = values(grid)
        ok = feasible(f_grid, kl_grid, perf_grid)
        ok[0] = True  # the old parameters (the grid's centre) are feasible: J = j_old >= xi there
        starts = _separated_best(grid[ok], f_grid[ok], N_STARTS,
                                 START_SEPARATION * np.sqrt(2 * cfg.eps))
        # O(1) scales over the trust region for SLSQP's merit function and stopping test
        f_scale = max(float(np.ptp(f_grid[np.isfinite(f_grid)])), 1e-12)
        p_scale = max(float(np.ptp(perf_grid[np.isfinite(perf_grid)])), 1e-12)
        bound = 1.5 * float(np.max(np.abs(grid)))
        constraints = [{"type": "ineq", "fun": lambda z: (cfg.eps - values(z)[1][0]) / cfg.eps,
                        "jac": lambda z: -kl_grad(z, old) / cfg.eps}]
        if minimise_kl:
            objective = lambda z: (float(values(z)[0][0]) / f_scale,  # noqa: E731
                                   kl_grad(z, target) / f_scale)
            constraints.append({"type": "ineq",
                                "fun": lambda z: (values(z)[2][0] - cfg.xi) / p_scale,
                                "jac": lambda z: perf_grad(z) / p_scale})
        else:
            objective = lambda z: (float(values(z)[0][0]) / f_scale,  # noqa: E731
                                   -perf_grad(z) / f_scale)

        best_z, best_f = starts[0], float(values(starts[0])[0][0])
        converged, errors = [], []  # objectives where SLSQP reported convergence
        for start in starts:
            try:
                result = optimize.minimize(objective, start, jac=True, method="SLSQP",
                                           bounds=[(-bound, bound)] * len(start),
                                           constraints=constraints,
                                           options={"maxiter": 200, "ftol": 1e-12})
            except (ValueError, np.linalg.LinAlgError, FloatingPointError) as err:
                errors.append(f"{type(err).__name__}: {err}")
                continue
            z = _last_feasible(start, result.x, lambda z: bool(feasible(*values(z))[0]))
            f = float(values(z)[0][0])
            if result.success:
                converged.append(f)
            if f <= best_f:
                best_z, best_f = z, f
        # solved: a converged polish reached the best answer (SLSQP may stop a rounding error
        # short of it with "positive directional derivative" from another start)
        best_ok = any(f <= best_f + 1e-9 * f_scale for f in converged)
        if errors:
            info["solver_error"] = errors[0]
        f_old = float(f_grid[0])
        if best_ok or best_f < f_old:  # scalars compared, not (value, grad)
            if np.any(best_z):  # z = 0 is the old parameters, exactly (not exp(log(shape)))
                self.shape, self.rate = (float(p[0]) for p in params(best_z))
            info["status"] = "solved" if best_ok else "accepted feasible improvement"
        else:
            best_z = np.zeros(whiten.shape[1])
            info["status"] = "solver failed: kept the old distribution"
        _, kl_new, perf_new = values(best_z)
        w = np.exp(gamma_logpdf(alphas, self.shape, self.rate) - log_p_old)
        info.update({
            "kl_step": gamma_kl(self.shape, self.rate, *old), "starts": len(starts),
            "is_return": float(np.mean(w * returns)),
            "ess": float(w.sum() ** 2 / np.sum(w ** 2)),
            "performance_active": bool(self.threshold_reached and perf_new[0]
                                       <= cfg.xi + 1e-3 * max(1.0, abs(cfg.xi))),
            "trust_active": bool(kl_new[0] >= cfg.eps * (1 - 1e-3))})
        return self._finish(info)

    def _finish(self, info: dict[str, Any]) -> dict[str, Any]:
        self.n_updates += 1
        info.update({"shape": self.shape, "rate": self.rate, "mean": self.mean,
                     "kl_to_target": self.kl_to_target(),
                     "threshold_reached": self.threshold_reached})
        return info

    # ------------------------------------------------------------------ persistence
    def state_dict(self) -> dict[str, Any]:
        return {"shape": self.shape, "rate": self.rate, "alphas": list(self.alphas),
                "returns": list(self.returns), "threshold_reached": self.threshold_reached,
                "n_updates": self.n_updates, "rng": self.rng.bit_generator.state,
                "config": dataclasses.asdict(self.cfg)}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        if state["config"] != dataclasses.asdict(self.cfg):
            raise ValueError("curriculum state was saved with another SPDL config")
        self.shape, self.rate = float(state["shape"]), float(state["rate"])
        self.alphas, self.returns = list(state["alphas"]), list(state["returns"])
        self.threshold_reached = bool(state["threshold_reached"])
        self.n_updates = int(state["n_updates"])
        self.rng.bit_generator.state = state["rng"]


def _fisher_whitening(shape: float, learn_rate: bool) -> np.ndarray:
    """A with A^T F A = I, F the Fisher information of Gamma(shape, rate) in (log shape, log
    rate), [[k^2 psi1(k), -k], [-k, k]] (it does not depend on the rate), so that
    KL(p_{x_old + A z} || p_old) = |z|^2 / 2 + O(|z|^3). Without ``learn_rate``, the one column
    that moves the log shape alone."""
    k = float(shape)
    fisher = np.array([[k * k * special.polygamma(1, k), -k], [-k, k]])
    if not learn_rate:
        return np.array([[1.0 / np.sqrt(fisher[0, 0])], [0.0]])
    return np.linalg.inv(np.linalg.cholesky(fisher).T)


def _trust_region_grid(kl: Callable[[np.ndarray], np.ndarray], eps: float, dim: int) -> np.ndarray:
    """Points (rows; the first is the centre z = 0) inside the trust region ``kl(z) <= eps`` of
    the whitened coordinates, vectorised ``kl`` over rows: ``GRID_RADII`` radii out to the
    region's boundary along each of ``GRID_ANGLES`` directions (the two of the line for the shape
    alone), the boundary found by bisection along all directions at once. The region is close to
    the disc |z| <= sqrt(2 eps), so the points cover it evenly in every direction."""
    if dim == 1:
        directions = np.array([[1.0], [-1.0]])
    else:
        angles = np.arange(GRID_ANGLES) * 2 * np.pi / GRID_ANGLES
        directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    radii = 2 * np.sqrt(2 * eps) * np.ones(len(directions))
    for _ in range(40):  # grow until outside (a non-finite KL counts as outside)
        inside = kl(radii[:, None] * directions) < eps
        if not inside.any():
            break
        radii[inside] *= 2
    lo, hi = np.zeros_like(radii), radii
    for _ in range(50):
        mid = (lo + hi) / 2
        inside = kl(mid[:, None] * directions) < eps
        lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
    n_radii = GRID_RADII * (4 if dim == 1 else 1)
    fractions = np.arange(1, n_radii + 1) / n_radii
    rings = (lo[:, None, None] * fractions[None, :, None] * directions[:, None, :]).reshape(-1, dim)
    return np.concatenate([np.zeros((1, dim)), rings])


def _separated_best(points: np.ndarray, values: np.ndarray, n: int, separation: float) -> list:
    """Up to ``n`` points of lowest value, each at least ``separation`` from those chosen before
    (the best points of a fine grid would otherwise all lie in one basin)."""
    chosen: list[np.ndarray] = []
    free = np.ones(len(points), dtype=bool)
    while len(chosen) < n and free.any():
        best = points[np.flatnonzero(free)[np.argmin(values[free])]]
        chosen.append(best)
        free &= np.linalg.norm(points - best, axis=1) >= separation
    return chosen


def _last_feasible(start: np.ndarray, end: np.ndarray, feasible: Callable[[np.ndarray], bool],
                   steps: int = 40) -> np.ndarray:
    """``end`` if feasible, else the farthest feasible point found by bisection on the segment
    from the feasible ``start``: a local solver may end a rounding error outside a constraint."""
    if feasible(end):
        return end
    lo, hi = 0.0, 1.0
    for _ in range(steps):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if feasible(start + mid * (end - start)) else (lo, mid)
    return start + lo * (end - start)
