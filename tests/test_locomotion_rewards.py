"""Each Table 3 term against a value worked out by hand from a constructed state."""
import math

import numpy as np
import pytest

from environments.locomotion_config import RewardConfig
from environments.locomotion_rewards import TERMS, LocoState, reward_terms

F = 0.5  # penalty schedule factor used below


def constructed_state() -> LocoState:
    joint_pos = np.zeros((1, 12))
    joint_pos[0, 0] = 1.0     # above its high limit 0.8
    joint_pos[0, 2] = -3.0    # below its low limit -2.8
    return LocoState(
        lin_vel=np.array([[0.5, 0.1, 0.2]]), ang_vel=np.array([[0.3, -0.4, 0.5]]),
        gravity=np.array([[0.1, -0.2, -0.97]]), height=np.array([0.25]), joint_pos=joint_pos,
        joint_acc=np.full((1, 12), 10.0), torques=np.full((1, 12), 2.0),
        action=np.full((1, 12), 0.1), last_action=np.zeros((1, 12)),
        first_contact=np.array([[True, False, False, True]]),
        air_time=np.array([[0.4, 0.1, 0.0, 0.3]]),
        contact=np.array([[True, True, False, False]]), self_collision=np.array([True]),
        command=np.array([[0.6, -0.1, 0.3]]),
        joint_low=np.full(12, -2.8), joint_high=np.full(12, 0.8))


# weighted value = 0.02 * weight * (F if weight < 0) * raw term, raw terms by hand:
HAND = {
    "tracking_lin_vel": 0.02 * 2.0 * math.exp(-math.sqrt(0.1 ** 2 + 0.2 ** 2) / 0.25),
    "tracking_ang_vel": 0.02 * 1.0 * math.exp(-0.2 / 0.25),
    "height": 0.02 * -30.0 * F * 0.02,
    "self_collision": 0.02 * -0.7 * F * 1.0,
    "joint_limit": 0.02 * -10.0 * F * 2.0,
    "orientation": 0.02 * -0.4 * F * (0.01 + 0.04),
    "ang_vel_xy": 0.02 * -1.0 * F * (0.09 + 0.16),
    "lin_vel_z": 0.02 * -2.0 * F * 0.04,
    "torques": 0.02 * -2e-4 * F * 48.0,
    "dof_acc": 0.02 * -2.5e-7 * F * 1200.0,
    "action_rate": 0.02 * -0.02 * F * 0.12,
    "feet_air_time": 0.02 * 0.5 * ((0.4 - 0.25) + (0.3 - 0.25)),
    "feet_symmetry": 0.02 * -0.5 * F * 2.0,
}


def test_hand_table_covers_every_term():
    assert set(HAND) == set(TERMS)


@pytest.mark.parametrize("name", sorted(HAND))
def test_term_matches_hand_value(name):
    terms = reward_terms(constructed_state(), RewardConfig(), penalty_factor=F)
    assert terms[name][0] == pytest.approx(HAND[name], rel=1e-9, abs=1e-12)


def test_air_time_is_zero_for_standing_commands():
    s = constructed_state()
    s.command = np.array([[0.05, 0.0, 0.8]])  # |v_cmd_xy| below 0.1 m/s
    assert reward_terms(s, RewardConfig())["feet_air_time"][0] == 0.0


def test_penalty_schedule_ramps_linearly():
    cfg = RewardConfig(penalty_scale_start=0.2, penalty_ramp_steps=1000)
    assert cfg.penalty_factor(0) == pytest.approx(0.2)
    assert cfg.penalty_factor(500) == pytest.approx(0.6)
    assert cfg.penalty_factor(5000) == pytest.approx(1.0)


def test_sign_typos_resolved_as_penalties():
    scales = RewardConfig().scales
    assert scales.orientation < 0 and scales.lin_vel_z < 0
