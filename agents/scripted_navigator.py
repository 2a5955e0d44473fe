"""Scripted navigation policies: calibration protagonists that belong to no method.

* :class:`GoToTargetPolicy`, the straight walker: walk towards the target, turning to face it.
  It is the reference protagonist the shipped benchmark adversary was trained against.
* :class:`SwervePolicy`, the swerver: the straight walker, turning and stepping away from the
  nearest box when that box is close ahead (the rule is in its docstring).

Both read the current navigation frame (:mod:`environments.navigation`: the target position in
the body frame at entries 7, 8; the vector to the closest point of the nearest box in the body
frame at 9, 10) and output navigation actions in [-1, 1]^3 (forward, sideways, yaw rate; zero is
standing still, the command ranges being symmetric). Evaluated as rows of the benchmark tables,
they show how hard a protocol is for a protagonist that does not learn.
"""
from __future__ import annotations

import numpy as np
from mushroom_rl.core import Agent
from mushroom_rl.policy import Policy

TARGET_IN_BODY = slice(7, 9)
OBSTACLE_IN_BODY = slice(9, 11)


class GoToTargetPolicy(Policy):
    def __init__(self, turn_gain: float = 1.5):
        self.turn_gain = float(turn_gain)
        self._add_save_attr(turn_gain="primitive")

    def draw_action(self, state):
        tx, ty = np.asarray(state)[TARGET_IN_BODY]
        bearing = np.arctan2(ty, tx)
        forward = np.clip(np.cos(bearing), 0.0, 1.0) * np.clip(np.hypot(tx, ty), 0.0, 1.0)
        return np.array([forward, 0.0, np.clip(self.turn_gain * bearing, -1.0, 1.0)])

    def reset(self):
        pass


class SwervePolicy(Policy):
    """The straight walker, swerving around the nearest box when it is close ahead.

    With (ox, oy) the body-frame vector to the closest point of the nearest box: the box is
    *close ahead* when 0 < ox < ``ahead`` (2 m) and |oy| < ``lateral`` (0.9 m). Then, with the
    urgency u = 1 - ox / ``ahead`` (0 at 2 m, 1 at contact) and the side s = +1 (left) when the
    box lies to the right (oy < 0; a box dead ahead counts as right), -1 otherwise, the policy
    aims ``max_turn`` x u (up to 70 degrees) to side s of the target's bearing, walks forward
    with the cosine of the remaining heading error and steps sideways at s x u of full
    speed. Otherwise it is the straight walker. The turn is proportional to the heading error
    (``turn_gain``), as the straight walker's."""

    def __init__(self, turn_gain: float = 1.5, ahead: float = 2.0, lateral: float = 0.9,
                 max_turn_deg: float = 70.0):
        self.turn_gain, self.ahead, self.lateral = float(turn_gain), float(ahead), float(lateral)
        self.max_turn = float(np.deg2rad(max_turn_deg))
        self._add_save_attr(turn_gain="primitive", ahead="primitive", lateral="primitive",
                            max_turn="primitive")

    def draw_action(self, state):
        state = np.asarray(state)
        tx, ty = state[TARGET_IN_BODY]
        ox, oy = state[OBSTACLE_IN_BODY]
        urgency, side = 0.0, 0.0
        if 0.0 < ox < self.ahead and abs(oy) < self.lateral:
            urgency, side = 1.0 - ox / self.ahead, (1.0 if oy <= 0.0 else -1.0)
        error = np.arctan2(ty, tx) + side * urgency * self.max_turn
        error = (error + np.pi) % (2 * np.pi) - np.pi
        forward = np.clip(np.cos(error), 0.0, 1.0) * np.clip(np.hypot(tx, ty), 0.0, 1.0)
        return np.array([forward, side * urgency, np.clip(self.turn_gain * error, -1.0, 1.0)])

    def reset(self):
        pass


CALIBRATION_POLICIES = {"straight": GoToTargetPolicy, "swerve": SwervePolicy}
"""The calibration protagonists by name."""


class ScriptedNavigator(Agent):
    """A scripted navigation policy (``straight`` or ``swerve``) as a MushroomRL agent (learns
    nothing)."""

    def __init__(self, mdp_info, turn_gain: float = 1.5, rule: str = "straight"):
        if rule not in CALIBRATION_POLICIES:
            raise ValueError(f"unknown scripted rule {rule!r}; allowed: "
                             f"{', '.join(CALIBRATION_POLICIES)}")
        super().__init__(mdp_info, CALIBRATION_POLICIES[rule](turn_gain))

    def fit(self, dataset, **info):
        pass
