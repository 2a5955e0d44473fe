"""The Gamma curriculum: KL against numerical integration, updates on hand-made buffers."""
import numpy as np
import pytest
from scipy import integrate, stats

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


def test_the_update_finds_the_better_of_two_local_optima(monkeypatch):
    from hiqarl import spdl
    alphas, returns, xi = two_bump_buffer()
    reference = grid_optimum(alphas, returns, xi, eps=1.0)
    results = {}
    for starts in (1, spdl.N_STARTS):
        monkeypatch.setattr(spdl, "N_STARTS", starts)
        c = GammaCurriculum(SPDLConfig(init_shape=20.0, init_rate=20.0, eps=1.0, xi=xi,
                                       buffer_size=30))
        for a, j in zip(alphas, returns):
            c.add(a, j)
        info = c.update()
        w = np.exp(gamma_logpdf(alphas, c.shape, c.rate) - gamma_logpdf(alphas, 20.0, 20.0))
        assert np.mean(w * returns) >= xi - 1e-6 and gamma_kl(c.shape, c.rate, 20, 20) <= 1 + 1e-6
        results[starts] = c.kl_to_target()
    assert results[1] > reference + 100  # from the old parameters alone: the worse basin
    assert results[spdl.N_STARTS] <= reference + 1.0  # the grid's optimum, to its resolution
    assert info["performance_active"] and info["starts"] == spdl.N_STARTS
    w = np.exp(gamma_logpdf(alphas, c.shape, c.rate) - gamma_logpdf(alphas, 20.0, 20.0))
    assert info["ess"] == pytest.approx(w.sum() ** 2 / np.sum(w ** 2)) and 1 <= info["ess"] <= 30
    assert info["is_return"] == pytest.approx(np.mean(w * returns))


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
    assert PRESETS["paper"].spdl.xi == pytest.approx(237.1)
    quick = (1.3 * (1 - g ** 90) / (1 - g) + 10.5 * (g ** 90 - g ** 120) / (1 - g)
             + 1.3 * (1 - g ** 120) / (1 - g)) / 2  # 12-s episodes: 120 navigation steps
    assert PRESETS["quick"].spdl.xi == pytest.approx(quick, abs=0.05)
