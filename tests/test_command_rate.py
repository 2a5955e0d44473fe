"""The command rate limiter between the navigation and the locomotion level."""
import numpy as np
import pytest

from agents.command_rate import CommandRateLimiter


def test_ramps_from_rest_at_the_given_rates_and_holds_on_arrival():
    limiter = CommandRateLimiter((2.0, 2.0, 4.0), dt=0.02)  # steps of 0.04, 0.04, 0.08
    requested = np.array([0.1, -0.06, -1.0])
    out = [limiter(requested) for _ in range(3)]
    assert np.allclose(out[0], [0.04, -0.04, -0.08])
    assert np.allclose(out[1], [0.08, -0.06, -0.16])
    assert np.allclose(out[2], [0.1, -0.06, -0.24])
    for _ in range(20):
        last = limiter(requested)
    assert np.array_equal(last, requested)  # arrived: exactly the request
    back = limiter(np.zeros(3))
    assert np.allclose(back, [0.06, -0.02, -0.92])
    limiter.reset()
    assert np.allclose(limiter(requested), [0.04, -0.04, -0.08])


def test_rows_are_limited_independently():
    limiter = CommandRateLimiter((1.0, 1.0, 1.0), dt=0.5, n=2)
    out = limiter(np.array([[2.0, 0.0, 0.25], [-0.1, 3.0, 0.0]]))
    assert np.allclose(out, [[0.5, 0.0, 0.25], [-0.1, 0.5, 0.0]])


@pytest.mark.parametrize("rate", [(0.0, 1.0, 1.0), (1.0, 1.0), (1.0, float("inf"), 1.0)])
def test_refuses_rates_that_are_not_three_positive_numbers(rate):
    with pytest.raises(ValueError, match="three positive numbers"):
        CommandRateLimiter(rate, dt=0.02)
