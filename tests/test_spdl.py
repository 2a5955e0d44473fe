"""The Gamma curriculum: KL against numerical integration, updates on hand-made buffers."""
import warnings

import numpy as np
import pytest
from scipy import integrate, optimize, special, stats

from foundation.config import ConfigError
from hiqarl.spdl import GammaCurriculum, SPDLConfig, gamma_kl, gamma_kl_grad, gamma_logpdf


@pytest.mark.parametrize("p,q", [((50, 1000), (1, 1000)), ((2.0, 3.0), (5.0, 1.5)),
                                 ((1.0, 1.0), (1.0, 1.0)), ((7.5, 20.0), (3.0, 4.0))])
def test_gamma_kl_matches_numerical_integration(p, q):
    fp = stats.gamma(p[0], scale=1 / p[1])
    fq = stats.gamma(q[0], scale=1 / q[1])
    lo, hi = fp.ppf(1e-12), fp.ppf(1 - 1e-12)
    numeric, _ = integrate.quad(lambda x: fp.pdf(x) * (fp.logpdf(x) - fq.logpdf(x)), lo, hi,
                                limit=500, points=[fp.mean()])
    assert gamma_kl(*p, *q) == pytest.approx(numeric, rel=1e-6, abs=1e-9)


def test_reference_sizing():
    assert gamma_kl(50, 1000, 1, 1000) == pytest.approx(46.6, abs=0.05)  # ~100 updates of eps 0.5


def test_logpdf_equals_scipy_on_a_grid():
    """The written-out log-density is scipy's up to rounding, over the shapes and rates the
    curriculum visits (QARL's and ours initial, the target, between) and alpha over 7 decades."""
    alpha = np.logspace(-6, 1, 141)
    for shape in (0.5, 1.0, 2.0, 17.3, 50.0, 300.0):
        for rate in (0.3, 1.0, 50.0, 112.7, 1000.0):
            ours = gamma_logpdf(alpha, shape, rate)
            theirs = stats.gamma.logpdf(alpha, shape, scale=1.0 / rate)
            assert ours == pytest.approx(theirs, rel=1e-12, abs=1e-12), (shape, rate)


@pytest.mark.parametrize("shape,rate", [(50.0, 50.0), (50.0, 1000.0), (1.0, 1000.0), (0.4, 2.0)])
def test_sampling_keeps_numpys_stream(shape, rate):
    """sample draws exactly what numpy's ``rng.gamma`` draws from the same seed, and leaves the
    generator in the same state (the same stream for what follows)."""
    cur = GammaCurriculum(SPDLConfig(init_shape=shape, init_rate=rate), seed=11)
    rng = np.random.default_rng(11)
    for n in (1, 7, 30):
        expected = np.maximum(rng.gamma(shape, 1.0 / rate, size=n), 1e-12)
        assert np.array_equal(cur.sample(n), expected)
    assert cur.rng.bit_generator.state == rng.bit_generator.state


def test_kl_gradient_matches_finite_differences():
    a, b, h = 4.0, 30.0, 1e-6
    num = [(gamma_kl(a + h, b, 1, 1000) - gamma_kl(a - h, b, 1, 1000)) / (2 * h),
           (gamma_kl(a, b + h, 1, 1000) - gamma_kl(a, b - h, 1, 1000)) / (2 * h)]
    assert gamma_kl_grad(a, b, 1, 1000) == pytest.approx(num, rel=1e-5)


# QARL's initial Gamma(50, 1000), mean 0.05: the hand-made buffers below are sized for it.
QARL_INIT = dict(init_shape=50.0, init_rate=1000.0)


def filled(cur: GammaCurriculum, J_of_alpha) -> GammaCurriculum:
    for alpha in cur.sample(cur.cfg.buffer_size):
        cur.add(alpha, J_of_alpha(alpha))
    return cur


@pytest.mark.parametrize("learn_rate", [True, False])
def test_high_return_moves_towards_the_target_inside_the_trust_region(learn_rate):
    cfg = SPDLConfig(xi=10.0, eps=0.5, learn_rate=learn_rate, **QARL_INIT)
    cur = filled(GammaCurriculum(cfg, seed=1), lambda a: 50.0)  # J well above xi everywhere
    before = (cur.shape, cur.rate, cur.kl_to_target())
    info = cur.update()
    assert info["status"] in ("solved", "accepted feasible improvement")
    assert cur.kl_to_target() < before[2]            # closer to Gamma(1, 1000)
    assert gamma_kl(cur.shape, cur.rate, *before[:2]) <= 0.5 + 1e-6  # trust region
    assert info["kl_step"] > 0.4                     # and it uses most of it
    assert cur.mean < before[0] / before[1]          # towards rational: lower temperature
    if not learn_rate:
        assert cur.rate == before[1]


def test_far_below_threshold_does_not_move():
    cur = filled(GammaCurriculum(SPDLConfig(xi=100.0, **QARL_INIT), seed=2), lambda a: -5.0)
    before = (cur.shape, cur.rate)
    info = cur.update()
    assert (cur.shape, cur.rate) == before and "no update" in info["status"]
    assert not cur.alphas  # the buffer is consumed


def test_performance_constraint_limits_the_step():
    # J falls as the temperature drops (a more rational adversary): the xi constraint binds
    J = lambda a: 1000.0 * a  # noqa: E731  (mean J 50 at mean alpha 0.05)
    free = filled(GammaCurriculum(SPDLConfig(xi=0.0, **QARL_INIT), seed=3), J)
    tight = filled(GammaCurriculum(SPDLConfig(xi=48.0, **QARL_INIT), seed=3), J)
    free.update()
    tight.update()
    assert tight.kl_to_target() > free.kl_to_target()
    assert tight.mean > free.mean


def test_lost_threshold_freezes_and_state_round_trip():
    cur = filled(GammaCurriculum(SPDLConfig(xi=10.0, **QARL_INIT), seed=4), lambda a: 50.0)
    cur.update()
    assert cur.threshold_reached
    filled(cur, lambda a: 0.0)
    before = (cur.shape, cur.rate)
    cur.update()
    assert (cur.shape, cur.rate) == before
    other = GammaCurriculum(SPDLConfig(xi=10.0, **QARL_INIT), seed=99)
    other.load_state_dict(cur.state_dict())
    assert (other.shape, other.rate, other.threshold_reached) == (cur.shape, cur.rate, True)
    assert np.array_equal(other.sample(5), cur.sample(5))
    with pytest.raises(ValueError, match="another SPDL config"):
        GammaCurriculum(SPDLConfig(xi=11.0, **QARL_INIT)).load_state_dict(cur.state_dict())


def test_bad_input():
    with pytest.raises(ConfigError, match="eps=0.0 must be > 0"):
        SPDLConfig(eps=0.0).validate()
    with pytest.raises(ConfigError, match="init_shape=-1.0 must be a positive number"):
        SPDLConfig(init_shape=-1.0).validate()
    with pytest.raises(ConfigError, match="xi=nan must be a finite number"):
        SPDLConfig(xi=float("nan")).validate()
    cur = GammaCurriculum(SPDLConfig())
    with pytest.raises(ValueError, match="alpha=0.0 must be a positive number"):
        cur.add(0.0, 1.0)


def two_bump_buffer():
    """30 temperatures from Gamma(20, 20) whose returns peak near alpha = 0.82 and 1.30: the
    importance-sampled performance constraint has two feasible basins."""
    rng = np.random.default_rng(97)
    alphas = rng.gamma(20.0, 1 / 20.0, 30)
    c1, c2 = rng.uniform(0.6, 1.0), rng.uniform(1.0, 1.5)
    returns = 100 * (np.exp(-((alphas - c1) / 0.08) ** 2)
                     + np.exp(-((alphas - c2) / 0.08) ** 2)) - rng.uniform(20, 60)
    return alphas, returns, float(np.mean(returns)) - rng.uniform(0, 5)


def grid_optimum(alphas, returns, xi, eps, old=(20.0, 20.0)):
    """min KL(p || Gamma(1, 1000)) over a 121 x 121 grid of log-parameters, feasible points only."""
    best = np.inf
    for dx in np.linspace(-1.5, 1.5, 121):
        for dy in np.linspace(-1.5, 1.5, 121):
            a, b = np.exp(np.log(old) + [dx, dy])
            if gamma_kl(a, b, *old) > eps:
                continue
            w = np.exp(gamma_logpdf(alphas, a, b) - gamma_logpdf(alphas, *old))
            if np.mean(w * returns) >= xi:
                best = min(best, gamma_kl(a, b, 1, 1000))
    return best


def local_solve_from_old(alphas, returns, xi, eps, old=(20.0, 20.0)):
    """eq. 2 by trust-constr alone, from the old parameters, in log-parameters: a local answer."""
    log_p_old = gamma_logpdf(alphas, *old)

    def perf(x):
        return np.mean(np.exp(gamma_logpdf(alphas, *np.exp(x)) - log_p_old) * returns)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = optimize.minimize(
            lambda x: gamma_kl(*np.exp(x), 1, 1000), np.log(old), method="trust-constr",
            constraints=[optimize.NonlinearConstraint(lambda x: gamma_kl(*np.exp(x), *old), -np.inf,
                                                      eps, keep_feasible=True),
                         optimize.NonlinearConstraint(perf, xi, np.inf)])
    assert gamma_kl(*np.exp(result.x), *old) <= eps + 1e-6 and perf(result.x) >= xi - 1e-6
    return result.fun


def test_the_update_finds_the_better_of_two_local_optima():
    from hiqarl import spdl
    alphas, returns, xi = two_bump_buffer()
    reference = grid_optimum(alphas, returns, xi, eps=1.0)
    assert local_solve_from_old(alphas, returns, xi, eps=1.0) > reference + 100  # the worse basin
    c = GammaCurriculum(SPDLConfig(init_shape=20.0, init_rate=20.0, eps=1.0, xi=xi, buffer_size=30))
    for a, j in zip(alphas, returns):
        c.add(a, j)
    info = c.update()
    w = np.exp(gamma_logpdf(alphas, c.shape, c.rate) - gamma_logpdf(alphas, 20.0, 20.0))
    assert np.mean(w * returns) >= xi - 1e-6 and gamma_kl(c.shape, c.rate, 20, 20) <= 1 + 1e-6
    assert c.kl_to_target() <= reference + 1.0  # the grid's optimum, to its resolution
    assert info["status"] == "solved"
    assert info["performance_active"] and info["starts"] == spdl.N_STARTS
    assert info["ess"] == pytest.approx(w.sum() ** 2 / np.sum(w ** 2)) and 1 <= info["ess"] <= 30
    assert info["is_return"] == pytest.approx(np.mean(w * returns))


# ---------------------------------------------------------------- eq. 2 against a global search
def realistic_buffer(seed, old, n, xi):
    """``n`` temperatures from the old Gamma and the discounted returns of succeeding (425) and
    failing (40) episodes with noise, success more likely at a higher temperature (a more random
    adversary); redrawn until the buffer's mean J lies in [xi, xi + 12], so that the update runs
    and the performance constraint tends to bind."""
    rng = np.random.default_rng(seed)
    mean = old[0] / old[1]
    while True:
        alphas = rng.gamma(old[0], 1 / old[1], n)
        centre, width = mean * rng.uniform(0.8, 1.05), mean * rng.uniform(0.02, 0.15)
        p = 0.15 + 0.85 / (1 + np.exp(-(alphas - centre) / width))
        returns = 40 + 385 * (rng.random(n) < p) + rng.normal(0, 10, n)
        if xi <= returns.mean() <= xi + 12:
            return alphas, returns


def gamma_kl_array(a1, b1, a2, b2):
    """``gamma_kl`` over arrays (KL(Gamma(a1, b1) || Gamma(a2, b2)), shape/rate)."""
    return (a2 * np.log(b1 / b2) + special.gammaln(a2) - special.gammaln(a1)
            + (a1 - a2) * special.digamma(a1) + (b2 - b1) * a1 / b1)


def brute_force_optimum(alphas, returns, old, xi, eps, learn_rate=True, target=(1.0, 1000.0)):
    """min KL(p || target) over the feasible points of eq. 2 by exhaustive search, independent of
    the update's parametrisation: a 151 x 151 grid in (log shape, log mean), where the Fisher
    information of the Gamma is diagonal (k^2 psi1(k) - k and k), over a box that holds the
    whole trust region (checked on its edges); then the same grid over the bounding box of its
    feasible points, then six times over 30 cells of the previous grid around its best point.
    Without ``learn_rate``, the same on the log shape alone (rate fixed), 2001 points."""
    k0, b0 = old
    log_p_old = gamma_logpdf(alphas, k0, b0)
    n = 151 if learn_rate else 2001
    centre = np.array([np.log(k0), np.log(k0 / b0)])
    half = np.array([3 * np.sqrt(eps), 3 * np.sqrt(eps / k0)])
    if not learn_rate:
        centre, half = centre[:1], np.array([3 * np.sqrt(eps / k0)])
    best = np.inf
    for level in range(8):
        axes = [np.linspace(c - h, c + h, n) for c, h in zip(centre, half)]
        points = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
        k = np.exp(points[:, 0])
        b = k / np.exp(points[:, 1]) if learn_rate else np.full(len(k), b0)
        with np.errstate(all="ignore"):
            w = np.exp(gamma_logpdf(alphas[None], k[:, None], b[:, None]) - log_p_old)
            perf = np.mean(w * returns, axis=1)
            trust, objective = gamma_kl_array(k, b, k0, b0), gamma_kl_array(k, b, *target)
        if level == 0:
            edge = np.any(np.abs(points - centre) >= half * (1 - 1e-9), axis=1)
            assert np.all(trust[edge] > eps), "the box cuts the trust region"
        feasible = (trust <= eps) & (perf >= xi) & np.isfinite(objective)
        objective[~feasible] = np.inf
        i = int(np.argmin(objective))
        best, cell = objective[i], 2 * half / (n - 1)
        if level == 0:  # next, the feasible set's bounding box
            lo = points[feasible].min(axis=0) - 2 * cell
            hi = points[feasible].max(axis=0) + 2 * cell
            centre, half = (lo + hi) / 2, (hi - lo) / 2
        else:
            centre, half = points[i], 30 * cell
    return best


def updated(old, alphas, returns, xi, learn_rate=True):
    cur = GammaCurriculum(SPDLConfig(init_shape=old[0], init_rate=old[1], xi=xi, eps=0.5,
                                     learn_rate=learn_rate, buffer_size=len(alphas)))
    for a, j in zip(alphas, returns):
        cur.add(a, j)
    return cur, cur.update()


def assert_feasible(cur, old, alphas, returns, xi):
    w = np.exp(gamma_logpdf(alphas, cur.shape, cur.rate) - gamma_logpdf(alphas, *old))
    assert np.mean(w * returns) >= xi - 1e-6 and gamma_kl(cur.shape, cur.rate, *old) <= 0.5 + 1e-6


REALISTIC_OLD = [(45.42, 82.18), (30.0, 50.0), (80.0, 120.0), (20.0, 40.0), (120.0, 200.0),
                 (10.0, 25.0)]
"""Old parameters of the realistic buffers."""


@pytest.mark.parametrize("xi,n_buffers,learn_rate", [(237.1, 18, True), (150.0, 12, True),
                                                     (237.1, 6, False)])
def test_the_update_reaches_the_global_optimum_on_realistic_buffers(xi, n_buffers, learn_rate):
    """On each buffer (15 or 30 pairs), the update's KL to the target is the brute-force
    optimum's to 1 % of the step's decrease (and not below it by more: the search is sound)."""
    losses = []
    for i in range(n_buffers):
        old, n = REALISTIC_OLD[i % 6], (15, 30)[(i // 6) % 2]
        alphas, returns = realistic_buffer(i, old, n, xi)
        reference = brute_force_optimum(alphas, returns, old, xi, 0.5, learn_rate)
        cur, info = updated(old, alphas, returns, xi, learn_rate)
        assert_feasible(cur, old, alphas, returns, xi)
        assert info["status"] in ("solved", "accepted feasible improvement")
        if not learn_rate:
            assert cur.rate == old[1]
        step = gamma_kl(*old, 1, 1000) - reference
        losses.append((cur.kl_to_target() - reference) / step)
    assert np.all(np.abs(losses) <= 0.01), np.round(losses, 4)


def test_a_step_along_the_trust_regions_long_axis():
    """A buffer of 15 pairs (mean J 242.5 against xi 237.1) whose optimum lies at the far end of
    the trust region's long axis, the mean barely moving and the shape growing several-fold,
    where a local solver from the old parameters in log-parameters stops after a short step."""
    old, xi = (45.42, 82.18), 237.1
    alphas, returns = realistic_buffer(8, old, 15, xi)
    reference = brute_force_optimum(alphas, returns, old, xi, 0.5)
    assert local_solve_from_old(alphas, returns, xi, 0.5, old) > reference + 30
    cur, info = updated(old, alphas, returns, xi)
    assert_feasible(cur, old, alphas, returns, xi)
    assert reference < 507.5 and cur.kl_to_target() <= reference + 1e-3
    assert cur.shape > 200 and cur.mean == pytest.approx(old[0] / old[1], rel=0.1)
    assert info["status"] == "solved" and info["trust_active"] and info["kl_step"] > 0.499


def test_xi_lies_midway_between_a_succeeding_and_a_failing_episode():
    """Paper defaults: 1.3 per navigation step walking (0.8 m/s + heading 0.5), 10.5 at the
    target (10 + 0.5), gamma 0.99, 200 navigation steps, reached after 90 (9 s): geometric sums."""
    from environments.navigation_config import NavigationEnvConfig
    from hiqarl.adversarial_training import PRESETS, xi_between_success_and_failure
    g = 0.99
    success = 1.3 * (1 - g ** 90) / (1 - g) + 10.5 * (g ** 90 - g ** 200) / (1 - g)
    failure = 1.3 * (1 - g ** 200) / (1 - g)
    assert xi_between_success_and_failure(NavigationEnvConfig()) == pytest.approx(
        (success + failure) / 2, abs=0.05)
    assert PRESETS["paper"].resolved().spdl.xi == pytest.approx(237.1)
    quick = (1.3 * (1 - g ** 90) / (1 - g) + 10.5 * (g ** 90 - g ** 120) / (1 - g)
             + 1.3 * (1 - g ** 120) / (1 - g)) / 2  # 12-s episodes: 120 navigation steps
    assert PRESETS["quick"].resolved().spdl.xi == pytest.approx(quick, abs=0.05)
