"""The one config of the Go1 velocity-tracking task: commands, rewards, randomisation, termination."""
from __future__ import annotations

import dataclasses

from environments.go1_model import Go1SimConfig
from foundation.config import require


@dataclasses.dataclass(frozen=True)
class CommandRange:
    """Velocity-command ranges (body frame). Defaults: the range the navigation level commands."""

    vx: tuple[float, float] = (-0.8, 0.8)
    """Forward velocity range (m/s)."""
    vy: tuple[float, float] = (-0.4, 0.4)
    """Lateral velocity range (m/s)."""
    wz: tuple[float, float] = (-1.0, 1.0)
    """Yaw-rate range (rad/s)."""

    def validate(self) -> None:
        for name in ("vx", "vy", "wz"):
            lo, hi = getattr(self, name)
            require(lo <= hi, f"commands.{name}={getattr(self, name)}: low must be <= high")

    def contains(self, other: "CommandRange") -> bool:
        """Whether ``other`` lies inside this range (a policy trained here can follow it)."""
        return all(getattr(self, n)[0] - 1e-9 <= getattr(other, n)[0]
                   and getattr(other, n)[1] <= getattr(self, n)[1] + 1e-9
                   for n in ("vx", "vy", "wz"))


@dataclasses.dataclass(frozen=True)
class RewardScales:
    """Weights of the paper's Table 3 terms (before the overall 0.02 scale)."""

    tracking_lin_vel: float = 2.0
    """Table 3 'Velocity tracking' exp(-|v_xy - v_cmd|/sigma_xy)."""
    tracking_ang_vel: float = 1.0
    """Table 3 'Angular velocity tracking' exp(-|w_z - w_cmd|/sigma_z)."""
    height: float = -30.0
    """Table 3 'Height penalty' |h - h*|."""
    self_collision: float = -0.7
    """Table 3 'Self-collision penalty' (zero with contacts='feet': no robot-robot pairs exist)."""
    joint_limit: float = -10.0
    """Table 3 'Joint-limit-violation penalty', counted per joint outside its range."""
    orientation: float = -0.4
    """Table 3 'Base orientation' |g_xy|^2; the table prints +0.4, a sign typo (docs/deviations.md)."""
    ang_vel_xy: float = -1.0
    """Table 3 'Roll-pitch velocity penalty' |w_xy|^2."""
    lin_vel_z: float = -2.0
    """Table 3 'Z velocity penalty' v_z^2; the table prints +2, a sign typo (docs/deviations.md)."""
    torques: float = -2e-4
    """Table 3 'Joint torques' |tau|^2."""
    dof_acc: float = -2.5e-7
    """Table 3 'Joint accelerations' |qdd|^2 (qdd by finite difference over one control step)."""
    action_rate: float = -0.02
    """Table 3 'Action rate' |a_{t-1} - a_t|^2."""
    feet_air_time: float = 0.5
    """Table 3 'Feet airtime'. Chosen: reward sum((t_air - target) * new_contact) with a positive
    weight, as legged_gym does; the table's -0.1 would punish stepping (docs/deviations.md)."""
    feet_symmetry: float = -0.5
    """Table 3 'Feet symmetry contact' |c_FL - c_RR| + |c_FR - c_RL| (favours a trot)."""


@dataclasses.dataclass(frozen=True)
class RewardConfig:
    """Reward kernel widths, targets and the penalty schedule of section 4.1."""

    scales: RewardScales = RewardScales()
    """Per-term weights (Table 3)."""
    total_scale: float = 0.02
    """Table 3 caption: the weighted sum is scaled by 0.02 (= the control period)."""
    sigma_xy: float = 0.25
    """Width of the linear-velocity tracking kernel (m/s)."""
    sigma_z: float = 0.25
    """Width of the yaw-rate tracking kernel (rad/s)."""
    target_height: float = 0.27
    """h* of the height penalty (m): the Menagerie 'home' keyframe trunk height."""
    air_time_target: float = 0.25
    """Swing duration (s) above which a touch-down is rewarded."""
    min_command_for_air_time: float = 0.1
    """The air-time term is zero when |v_cmd_xy| is below this (m/s): standing still is allowed."""
    only_positive: bool = True
    """Clip the total reward at 0 (legged_gym's only_positive_rewards, Playground's Go1 clip):
    without it, early penalties make falling the best policy. Not in the paper."""
    penalty_scale_start: float = 0.1
    """Reward scheduling (section 4.1): penalty terms are multiplied by a factor that rises
    linearly from this value to 1 over ``penalty_ramp_steps``; the paper gives no numbers."""
    penalty_ramp_steps: int = 10_000_000
    """Environment steps over which the penalty factor reaches 1."""

    def validate(self) -> None:
        require(self.sigma_xy > 0 and self.sigma_z > 0, "reward sigmas must be > 0")
        require(0.0 <= self.penalty_scale_start <= 1.0,
                f"penalty_scale_start={self.penalty_scale_start} must be in [0, 1]")
        require(self.penalty_ramp_steps >= 0, "penalty_ramp_steps must be >= 0")

    def penalty_factor(self, env_steps: int) -> float:
        """The reward-scheduling factor applied to penalty (negative-weight) terms."""
        if self.penalty_ramp_steps == 0:
            return 1.0
        frac = min(1.0, env_steps / self.penalty_ramp_steps)
        return self.penalty_scale_start + (1.0 - self.penalty_scale_start) * frac


@dataclasses.dataclass(frozen=True)
class RandomizationConfig:
    """Domain randomisation of section 4.1 (commands, CoM-velocity pushes) and optional dynamics."""

    command_interval_s: float = 4.0
    """Commands are resampled within an episode every this many seconds."""
    zero_command_prob: float = 0.1
    """Probability that a resampled command is exactly zero (standing still)."""
    push_interval_s: float = 5.0
    """Mean time between pushes (s); each interval is drawn in [0.5, 1.5] times this."""
    push_velocity: float = 0.5
    """Pushes add U(-p, p) m/s to the trunk's horizontal velocity; 0 disables them."""
    randomize_friction: bool = False
    """Draw the floor friction per episode from ``friction``."""
    friction: tuple[float, float] = (0.4, 1.0)
    """Floor sliding-friction range."""
    randomize_mass: bool = False
    """Scale every link mass per episode by a factor from ``mass_scale``."""
    mass_scale: tuple[float, float] = (0.9, 1.1)
    """Link-mass scale range."""
    init_joint_noise: float = 0.1
    """Initial joint positions: home pose + U(-n, n) rad."""

    def validate(self) -> None:
        require(self.command_interval_s > 0, "command_interval_s must be > 0")
        require(0.0 <= self.zero_command_prob <= 1.0, "zero_command_prob must be in [0, 1]")
        require(self.push_interval_s > 0 and self.push_velocity >= 0,
                "push_interval_s must be > 0 and push_velocity >= 0")
        require(self.friction[0] <= self.friction[1] and self.mass_scale[0] <= self.mass_scale[1],
                "friction and mass_scale ranges need low <= high")


@dataclasses.dataclass(frozen=True)
class LocomotionEnvConfig:
    """The whole Go1 locomotion task."""

    sim: Go1SimConfig = Go1SimConfig()
    """Simulation options, shared with deployment."""
    commands: CommandRange = CommandRange()
    """Command ranges the policy is trained on."""
    reward: RewardConfig = RewardConfig()
    """Reward terms (Table 3) and scheduling."""
    randomization: RandomizationConfig = RandomizationConfig()
    """Domain randomisation."""
    horizon: int = 1000
    """Episode length in control steps (Table 1: horizon 1000 = 20 s at 50 Hz)."""
    gamma: float = 0.99
    """Discount (Table 1)."""
    fall_height: float = 0.15
    """Termination: trunk height below this (m) is a fall."""
    fall_tilt_cos: float = 0.5
    """Termination: a fall when the trunk's z axis is tilted more than arccos(this) (60 deg)."""
    contact_force_threshold: float = 1.0
    """A foot is in contact when its touch sensor reads more than this (N)."""

    def validate(self) -> None:
        require(self.horizon >= 1, f"horizon={self.horizon} must be >= 1")
        require(0.0 < self.gamma <= 1.0, f"gamma={self.gamma} must be in (0, 1]")
