"""Self-paced curriculum (SPDL) over the adversary's temperature: a Gamma distribution (eq. 2).

The paper's equation 2,

    min_w KL(p_w || mu)  s.t.  E_{p_w}[J(alpha)] >= xi,  KL(p_w || p_w') <= eps,

with p_w = Gamma(shape k, rate b) over alpha > 0, target mu = Gamma(1, 1e3) read as shape 1 and
rate 1000 (mean 1e-3, nearly rational; the paper gives no parametrisation: docs/deviations.md),
solved as self-paced RL solves it: the expectation is importance-sampled from buffered (alpha_i, J_i) pairs drawn from the
current distribution, the parameters are optimised in log space with scipy's ``trust-constr`` and
analytic gradients, and a failed solve is accepted only if it is feasible and improves the
objective (scalars compared; the QARL code compared a (value, gradient) tuple).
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
    rational, against the paper's "we start ... with a highly random adversary": with it, Hi-QARL's
    online success was 0 after 73 paper-scale iterations while RARL's was 0.6-1.0 (docs/reproduction.md)."""
    target_shape: float = 1.0
    """Target mu = Gamma(1, 1e3): shape 1."""
    target_rate: float = 1000.0
    """Target rate 1000 (mean 1e-3)."""
    eps: float = 0.5
    """Trust region: KL(p_new || p_old) <= eps per update (QARL's 0.5)."""
    xi: float = 0.0
    """Performance threshold on the protagonist's expected discounted return."""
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
        require(isinstance(self.xi, (int, float)) and np.isfinite(self.xi),
                f"xi={self.xi!r} must be a finite number")
        require(self.buffer_size >= 2, f"buffer_size={self.buffer_size} must be >= 2")


N_STARTS = 4
"""Starting points of each solve of eq. 2: the old parameters and the best feasible grid points."""
GRID_POINTS = 41
"""Grid points per parameter over the trust region, from which the starting points are chosen."""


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
    return float(a2 * np.log(b1 / b2) + special.gammaln(a2) - special.gammaln(a1)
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
        """Solve eq. 2 on the buffered pairs, clear the buffer; returns what happened."""
        cfg = self.cfg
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

        def unpack(x: np.ndarray) -> tuple[float, float]:
            return float(np.exp(x[0])), float(np.exp(x[1])) if cfg.learn_rate else old[1]

        def chain(x: np.ndarray, grad_ab: np.ndarray) -> np.ndarray:
            a, b = unpack(x)
            g = np.array([grad_ab[0] * a, grad_ab[1] * b])  # d/d log-params
            return g if cfg.learn_rate else g[:1]

        def perf(x: np.ndarray) -> tuple[float, np.ndarray]:
            a, b = unpack(x)
            w = np.exp(gamma_logpdf(alphas, a, b) - log_p_old)
            d_a = np.log(b) - special.digamma(a) + np.log(alphas)
            d_b = a / b - alphas
            value = float(np.mean(w * returns))
            return value, chain(x, np.array([np.mean(w * returns * d_a), np.mean(w * returns * d_b)]))

        def kl_target(x):
            a, b = unpack(x)
            return (gamma_kl(a, b, cfg.target_shape, cfg.target_rate),
                    chain(x, gamma_kl_grad(a, b, cfg.target_shape, cfg.target_rate)))

        def kl_old(x):
            a, b = unpack(x)
            return gamma_kl(a, b, *old), chain(x, gamma_kl_grad(a, b, *old))

        x0 = np.log(np.array(old if cfg.learn_rate else old[:1]))
        trust = optimize.NonlinearConstraint(lambda x: kl_old(x)[0], -np.inf, cfg.eps,
                                             jac=lambda x: kl_old(x)[1][None], keep_feasible=True)
        if self.threshold_reached:
            objective = kl_target
            constraints = [trust, optimize.NonlinearConstraint(
                lambda x: perf(x)[0], cfg.xi, np.inf, jac=lambda x: perf(x)[1][None])]
        else:  # before_threshold == "maximize_performance"
            objective = lambda x: tuple(-v for v in perf(x))  # noqa: E731
            constraints = [trust]

        def feasible(x: np.ndarray) -> bool:
            return (kl_old(x)[0] <= cfg.eps * (1 + 1e-6) and
                    (not self.threshold_reached or perf(x)[0] >= cfg.xi - 1e-9))

        # trust-constr finds a local optimum: start it from the old parameters and from the best
        # feasible points of a grid over the trust region; keep the best feasible answer
        grid = [x for x in _trust_region_grid(x0, lambda x: kl_old(x)[0], cfg.eps)
                if feasible(x)]
        grid.sort(key=lambda x: float(objective(x)[0]))
        starts = [x0] + grid[:N_STARTS - 1]
        best, best_ok, errors = None, False, []
        if len(starts) > 1:  # a feasible grid point is an answer too (not a converged one)
            best = starts[1] if float(objective(starts[1])[0]) < float(objective(x0)[0]) else None
        for start in starts:
            try:
                result = optimize.minimize(objective, start, jac=True, method="trust-constr",
                                           constraints=constraints,
                                           options={"maxiter": 200, "gtol": 1e-8, "xtol": 1e-10})
            except (ValueError, np.linalg.LinAlgError, FloatingPointError) as err:
                errors.append(f"{type(err).__name__}: {err}")
                continue
            if feasible(result.x) and (best is None or float(objective(result.x)[0])
                                       <= float(objective(best)[0])):
                best, best_ok = result.x, bool(result.success)
        if errors:
            info["solver_error"] = errors[0]
        improved = best is not None and float(objective(best)[0]) < float(objective(x0)[0])
        if best is not None and (best_ok or improved):  # scalars compared, not (value, grad)
            x = best
            self.shape, self.rate = unpack(x)
            info["status"] = "solved" if best_ok else "accepted feasible improvement"
        else:
            x = x0
            info["status"] = "solver failed: kept the old distribution"
        a, b = unpack(x)
        w = np.exp(gamma_logpdf(alphas, a, b) - log_p_old)
        info.update({
            "kl_step": gamma_kl(self.shape, self.rate, *old), "starts": len(starts),
            "is_return": float(np.mean(w * returns)),
            "ess": float(w.sum() ** 2 / np.sum(w ** 2)),
            "performance_active": bool(self.threshold_reached and perf(x)[0]
                                       <= cfg.xi + 1e-3 * max(1.0, abs(cfg.xi))),
            "trust_active": bool(kl_old(x)[0] >= cfg.eps * (1 - 1e-3))})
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


def _trust_region_grid(x0: np.ndarray, kl: Callable[[np.ndarray], float], eps: float,
                       n: int = GRID_POINTS) -> list[np.ndarray]:
    """The points of an ``n``-per-axis grid (log-parameters) inside the trust region
    ``kl(x) <= eps`` around ``x0``; the grid spans the region's extent along 16 directions (2
    for the shape alone), each found by bisection."""
    dim = len(x0)
    directions = ([np.array([1.0]), np.array([-1.0])] if dim == 1 else
                  [np.array([np.cos(t), np.sin(t)]) for t in np.arange(16) * np.pi / 8])
    extent = 0.0
    for d in directions:
        lo, hi = 0.0, 1.0
        while kl(x0 + hi * d) < eps and hi < 1e3:
            lo, hi = hi, 2 * hi
        for _ in range(50):
            mid = (lo + hi) / 2
            lo, hi = (mid, hi) if kl(x0 + mid * d) < eps else (lo, mid)
        extent = max(extent, hi)
    axis = np.linspace(-extent, extent, n)
    offsets = np.stack(np.meshgrid(*[axis] * dim, indexing="ij"), axis=-1).reshape(-1, dim)
    return [x0 + o for o in offsets if kl(x0 + o) <= eps]
