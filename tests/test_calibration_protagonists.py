"""The calibration protagonists' rules, on navigation frames worked out by hand."""
import math

import numpy as np
import pytest

from agents.scripted_navigator import GoToTargetPolicy, ScriptedNavigator, SwervePolicy


def frame(target, obstacle):
    """A navigation frame: target in the body frame at 7, 8; nearest box vector at 9, 10."""
    state = np.zeros(11)
    state[7:9], state[9:11] = target, obstacle
    return state


def test_straight_walker_by_hand():
    policy = GoToTargetPolicy()
    assert np.allclose(policy.draw_action(frame((3.0, 0.0), (0.5, 0.0))), [1.0, 0.0, 0.0])
    # target 45 degrees to the left, 0.5 m away: forward cos(45) x 0.5, turn 1.5 x pi/4 -> 1
    assert np.allclose(policy.draw_action(frame((0.5 / math.sqrt(2), 0.5 / math.sqrt(2)),
                                                (9.0, 0.0))),
                       [math.cos(math.pi / 4) * 0.5, 0.0, 1.0])


def test_swerver_walks_straight_when_no_box_is_close_ahead():
    policy = SwervePolicy()
    for obstacle in ((2.5, 0.0), (1.0, 1.0), (-0.5, 0.1)):  # too far, aside, behind
        assert np.allclose(policy.draw_action(frame((3.0, 0.0), obstacle)), [1.0, 0.0, 0.0])


@pytest.mark.parametrize("oy, side", [(-0.3, 1.0), (0.0, 1.0), (0.3, -1.0)])
def test_swerver_turns_and_steps_away_from_a_close_box(oy, side):
    # box 1 m ahead: urgency 1 - 1/2 = 0.5; aim 0.5 x 70 degrees to the free side
    action = SwervePolicy().draw_action(frame((3.0, 0.0), (1.0, oy)))
    error = side * 0.5 * math.radians(70)
    assert action == pytest.approx([math.cos(error), side * 0.5, max(-1, min(1, 1.5 * error))])


def test_swerver_turns_most_at_contact():
    action = SwervePolicy().draw_action(frame((3.0, 0.0), (1e-6, -0.1)))
    assert action[1] == pytest.approx(1.0, abs=1e-5) and action[2] == 1.0  # 70 deg x 1.5 > 1
    assert action[0] == pytest.approx(math.cos(math.radians(70)), abs=1e-5)


def test_unknown_rule_is_refused():
    with pytest.raises(ValueError, match="unknown scripted rule 'zigzag'"):
        ScriptedNavigator(None, rule="zigzag")
