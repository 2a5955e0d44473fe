"""Velocity-conditioned Go1 locomotion at 50 Hz as a MushroomRL ``Environment`` (section 4.1).

One class serves both uses: with ``n_envs=1`` it is an ordinary MushroomRL environment
(``reset``/``step``); with ``n_envs=N`` the batched ``reset_all``/``step_all`` step N Go1s on all
cores (``mujoco.batch.Batch``: C threads, results bit-identical at any thread count) and compute observations and rewards for the whole batch in numpy, which is what
:class:`hiqarl.vector_core.VectorCore` drives.

Observation (57 values, section 4.1), in this order:
  joint positions - home (12), joint velocities (12), velocimeter (3), gyro (3),
  projected gravity (3), trunk height (1), foot contacts (4), foot air times (4),
  command vx, vy, wz (3), previous action (12).
Action: 12 joint targets normalised around the home pose, target = home + action_scale * a,
bounded to the actuators' control range.
"""
from __future__ import annotations

import os
from typing import Any

import mujoco
import mujoco.batch
import numpy as np
from mushroom_rl.core import Environment, MDPInfo
from mushroom_rl.utils.spaces import Box

from environments.go1_model import Go1Indices, Go1SimConfig, build_go1_model
from environments.locomotion_config import CommandRange, LocomotionEnvConfig
from environments.locomotion_rewards import TERMS, LocoState, reward_terms
from foundation.errors import ConfigError, DivergenceError

OBS_LAYOUT = (("joint_pos", 12), ("joint_vel", 12), ("lin_vel", 3), ("ang_vel", 3),
              ("gravity", 3), ("height", 1), ("contact", 4), ("air_time", 4), ("command", 3),
              ("last_action", 12))
"""Names and sizes of the observation blocks, in order."""
OBS_DIM = sum(n for _, n in OBS_LAYOUT)
COMMAND_SLICE = slice(OBS_DIM - 15, OBS_DIM - 12)


def obs_slice(name: str) -> slice:
    """Where block ``name`` of :data:`OBS_LAYOUT` lies in the observation."""
    start = 0
    for block, size in OBS_LAYOUT:
        if block == name:
            return slice(start, start + size)
        start += size
    raise KeyError(f"unknown observation block {name!r}; blocks: {[b for b, _ in OBS_LAYOUT]}")


def default_threads() -> int:
    """Physics threads: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def projected_gravity(quat: np.ndarray) -> np.ndarray:
    """World gravity direction (0, 0, -1) in the body frame, for (N, 4) quaternions (w, x, y, z):
    -(2(xz - wy), 2(yz + wx), 1 - 2(x^2 + y^2)), in 7 array operations (it runs every step); the
    same values to the last bit as the formula written out (a zero may come out as -0.0)."""
    products = quat[:, _GRAVITY_A] * quat[:, _GRAVITY_B]  # xz yz xx | wy wx yy
    return (products[:, :3] + products[:, 3:] * _GRAVITY_SIGN) * _GRAVITY_SCALE + _GRAVITY_OFFSET


_GRAVITY_A, _GRAVITY_B = np.array([1, 2, 1, 0, 0, 2]), np.array([3, 3, 1, 2, 1, 2])
_GRAVITY_SIGN = np.array([-1.0, 1.0, 1.0])
_GRAVITY_SCALE, _GRAVITY_OFFSET = np.array([-2.0, -2.0, 2.0]), np.array([0.0, 0.0, -1.0])


REWARD_TERM_NAMES = tuple(TERMS)
"""Column order of ``info["reward_terms"]``: the weighted terms of Table 3."""


class UnstableSimulation(DivergenceError):
    """MuJoCo warned while stepping (``mjData.warning``): the physics blew up."""


WARNING_TEXT = {"mjWARN_INERTIA": "inertia matrix too close to singular",
                "mjWARN_CONTACTFULL": "too many contacts",
                "mjWARN_CNSTRFULL": "too many constraints",
                "mjWARN_BADQPOS": "NaN, infinite or huge position",
                "mjWARN_BADQVEL": "NaN, infinite or huge velocity",
                "mjWARN_BADQACC": "NaN, infinite or huge acceleration",
                "mjWARN_BADCTRL": "NaN, infinite or huge control"}
"""What each of MuJoCo's warnings (``mjtWarning``) says."""


def servo_stability(model: mujoco.MjModel) -> float:
    """timestep * omega of the stiffest mode of the joint servos at the model's home pose:
    omega^2 is the largest eigenvalue of K M^-1 over the actuated joints (K the position
    actuators' stiffnesses, M the joint-space inertia with the trunk free). MuJoCo's Euler
    integrator takes the actuators' stiffness explicitly (joint damping implicitly), and
    explicit (symplectic) Euler of an oscillator is stable only for timestep * omega < 2."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    dofs = model.jnt_dofadr[model.actuator_trnid[:, 0]]
    root_k = np.sqrt(np.maximum(-model.actuator_biasprm[:, 1], 0.0))  # kp of each servo
    block = np.linalg.inv(inertia)[np.ix_(dofs, dofs)]
    omega2 = np.linalg.eigvalsh(root_k[:, None] * block * root_k[None, :]).max()
    return float(model.opt.timestep * np.sqrt(max(omega2, 0.0)))


def check_servo_stability(model: mujoco.MjModel, sim: Go1SimConfig) -> None:
    """Refuse simulation options whose joint servos the integrator cannot follow
    (:func:`servo_stability` >= 2): their joints chatter at their torque limits and the robot
    falls at once, with no MuJoCo warning (the actuators' force limits keep the numbers finite)."""
    ratio = servo_stability(model)
    if ratio >= 2:
        top = sim.kp * (2 / ratio) ** 2
        raise ConfigError(f"sim.kp={sim.kp:g} with sim.timestep={sim.timestep:g} is unstable: the "
                          f"joint servos' timestep * omega is {ratio:.3g}, explicit Euler needs "
                          f"< 2; lower sim.kp below {top:.3g} or sim.timestep below "
                          f"{sim.timestep * 2 / ratio:.3g}")


class Go1Locomotion(Environment):
    """The Go1 velocity-tracking task of the paper's section 4.1 (Table 3 rewards)."""

    TERM_COLUMNS = ("reward_terms", REWARD_TERM_NAMES, "reward_")
    """The info key holding the per-term reward columns, their names, and the prefix of the
    named values the single-environment ``step`` returns."""

    def __init__(self, config: LocomotionEnvConfig = LocomotionEnvConfig(), n_envs: int = 1,
                 seed: int = 0, n_threads: int | None = None):
        config.validate()
        self.cfg = config
        self.n_envs = int(n_envs)
        if self.n_envs < 1:
            raise ValueError(f"n_envs={n_envs} must be >= 1")
        self._model = build_go1_model(config.sim, edit=self._edit_spec)
        self.ix = Go1Indices.of(self._model)
        check_servo_stability(self._model, config.sim)
        rand = config.randomization
        self.batch = mujoco.batch.Batch(self._model, nsim=self.n_envs,
                                        nthread=n_threads or min(default_threads(), self.n_envs))
        self._qpos, self._qvel = self.batch.bind("qpos"), self.batch.bind("qvel")
        self._ctrl, self._sensors = self.batch.bind("ctrl"), self.batch.bind("sensordata")
        self._actuator_force = self.batch.bind("actuator_force")
        self._warnings = self.batch.warning[:, :, 1]  # live: MuJoCo's counts since each reset
        self._friction = self.batch.expand("geom_friction") if rand.randomize_friction else None
        self._mass = self.batch.expand("body_mass") if rand.randomize_mass else None
        self._nominal_mass = self._model.body_mass.copy()
        self._dt = config.sim.control_dt
        self._act_low = (self.ix.ctrl_low - self.ix.home_ctrl) / config.sim.action_scale
        self._act_high = (self.ix.ctrl_high - self.ix.home_ctrl) / config.sim.action_scale
        c = config.commands
        self._command_low = np.array([c.vx[0], c.vy[0], c.wz[0]])
        self._command_high = np.array([c.vx[1], c.vy[1], c.wz[1]])
        self._command_steps = max(1, int(round(rand.command_interval_s / self._dt)))
        self._push_steps = rand.push_interval_s / self._dt
        self.env_steps = 0  # total control steps taken by the trainer (reward scheduling)
        self.penalty_factor_override: float | None = None
        n = self.n_envs
        self.command = np.zeros((n, 3))
        self.last_action = np.zeros((n, 12))
        self.prev_joint_vel = np.zeros((n, 12))
        self.air_time = np.zeros((n, 4))
        self.last_contact = np.zeros((n, 4), dtype=bool)
        self.command_age = np.zeros(n, dtype=np.int64)  # control steps since the last command change
        self._next_push = np.zeros(n)
        self.seed(seed)

        obs_high = np.full(OBS_DIM, np.inf)
        mdp_info = MDPInfo(Box(-obs_high, obs_high), Box(self._act_low, self._act_high),
                           config.gamma, config.horizon, self._dt)
        super().__init__(mdp_info)
        self._init_task()
        self.reset_all()

    # ------------------------------------------------------------------ hooks for derived tasks
    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        """Add task bodies to the Go1 scene before it is compiled (none for locomotion)."""

    def _init_task(self) -> None:
        """Bind task fields of the compiled batch; may replace ``self._mdp_info``."""

    def _reset_task(self, idx: np.ndarray) -> None:
        """Write the task's part of the initial state of environments ``idx`` (before forward)."""

    def _after_reset(self, idx: np.ndarray) -> None:
        """Task bookkeeping of freshly reset environments ``idx`` (state already read)."""

    # ------------------------------------------------------------------ MushroomRL single-env API
    def seed(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)

    def reset(self, state=None) -> np.ndarray:
        self._require_single("reset")
        return self.reset_all()[0]

    def step(self, action: np.ndarray):
        self._require_single("step")
        obs, reward, absorbing, info = self.step_all(np.asarray(action)[None])
        info = {k: v[0] for k, v in info.items()}
        key, names, prefix = self.TERM_COLUMNS
        info.update(zip((prefix + t for t in names), info.pop(key)))  # one named value per term
        return obs[0], float(reward[0]), bool(absorbing[0]), info

    def render(self, record: bool = False):
        raise NotImplementedError("use launchers/evaluate_locomotion.py for plots")

    def _require_single(self, what: str) -> None:
        if self.n_envs != 1:
            raise RuntimeError(f"{what}() is the single-environment API; with n_envs={self.n_envs}"
                               f" use {what}_all()")

    # ------------------------------------------------------------------ batched API
    @property
    def penalty_factor(self) -> float:
        if self.penalty_factor_override is not None:
            return self.penalty_factor_override
        return self.cfg.reward.penalty_factor(self.env_steps)

    def reset_all(self, mask: np.ndarray | None = None) -> np.ndarray:
        """Reset the environments where ``mask`` is true (all by default); return all observations."""
        idx = np.arange(self.n_envs) if mask is None else np.flatnonzero(mask)
        rand = self.cfg.randomization
        if len(idx):
            self.batch.reset(idx, keyframe=np.zeros(len(idx), dtype=int),
                             stage=mujoco.mjtStage.mjSTAGE_NONE)
            qpos = np.tile(self.ix.home_qpos, (len(idx), 1))
            yaw = self._rng.uniform(-np.pi, np.pi, len(idx))
            qpos[:, 3:7] = np.stack([np.cos(yaw / 2), 0 * yaw, 0 * yaw, np.sin(yaw / 2)], axis=1)
            noise = self._rng.uniform(-rand.init_joint_noise, rand.init_joint_noise, (len(idx), 12))
            qpos[:, 7:] = np.clip(qpos[:, 7:] + noise, self.ix.joint_low, self.ix.joint_high)
            self._qpos[idx] = qpos
            self._qvel[idx] = 0.0
            self._ctrl[idx] = self.ix.home_ctrl
            if self._friction is not None:
                self._friction[idx, self.ix.floor_geom, 0] = self._rng.uniform(*rand.friction,
                                                                               len(idx))
            if self._mass is not None:
                self._mass[idx] = self._nominal_mass * self._rng.uniform(
                    *rand.mass_scale, size=(len(idx),) + self._nominal_mass.shape)
                self.batch.set_const(idx)
            self._reset_task(idx)
            self.batch.forward(idx)
        # new arrays, not writes into them: the last step's reward inputs (advance_all) hold them
        self.last_action, self.last_contact = self.last_action.copy(), self.last_contact.copy()
        self.last_action[idx] = 0.0
        self.prev_joint_vel[idx] = 0.0
        self.air_time[idx] = 0.0
        self.last_contact[idx] = True
        self._resample_commands(idx)
        self._next_push[idx] = self._draw_push_interval(len(idx))
        self._read()
        self._after_reset(idx)
        return self._observe()

    # ------------------------------------------------------------------ exact resume
    _PHYSICS = ("qpos", "qvel", "act", "ctrl", "qacc_warmstart", "time")
    """The MuJoCo state a step starts from (sensors and forces are its outputs)."""
    _TASK = ("command", "last_action", "prev_joint_vel", "air_time", "last_contact",
             "command_age", "_next_push", "env_steps", "_torque", "_joint_pos", "_joint_vel",
             "_height", "_gravity", "_lin_vel", "_ang_vel", "_contact", "_self_contact")
    """Episode bookkeeping and what the last step read from the physics (:meth:`_read`)."""

    def state_dict(self) -> dict[str, Any]:
        """Everything the next steps depend on: every environment's physics state (with its
        randomised friction and masses), what its last step read, the in-flight episodes'
        bookkeeping and the generator, so that a run resumed from a checkpoint steps on exactly
        as the uninterrupted one."""
        state = {name: np.array(self.batch.bind(name)) for name in self._PHYSICS}
        state.update({name: np.array(getattr(self, name)) for name in self._TASK})
        state["friction"] = None if self._friction is None else np.array(self._friction)
        state["mass"] = None if self._mass is None else np.array(self._mass)
        state["rng"] = self._rng.bit_generator.state
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        for name in self._PHYSICS:
            self.batch.bind(name)[:] = state[name]
        for name in self._TASK:
            value = state[name]
            setattr(self, name, value.item() if value.ndim == 0 else value.copy())
        if self._friction is not None:
            self._friction[:] = state["friction"]
        if self._mass is not None:
            self._mass[:] = state["mass"]
            self.batch.set_const(np.arange(self.n_envs))
        self._rng.bit_generator.state = state["rng"]

    def set_commands(self, command: np.ndarray, mask: np.ndarray | None = None) -> None:
        """Set (vx, vy, wz) commands; ones outside the trained range are refused."""
        command = np.atleast_2d(np.asarray(command, dtype=np.float64))
        check_command_range(command, self.cfg.commands)
        idx = np.arange(self.n_envs) if mask is None else np.flatnonzero(mask)
        self.command[idx] = command if len(command) == len(idx) else command[0]
        self.command_age[idx] = 0

    def step_all(self, action: np.ndarray):
        """Advance every environment one control step; returns obs, reward, absorbing, info."""
        obs, fell, info, reward_inputs = self.advance_all(action)
        reward, reward_info = self.rewards_of([reward_inputs])
        info.update(reward_info)
        return obs, reward, fell, info

    def advance_all(self, action: np.ndarray):
        """:meth:`step_all` without the reward: returns obs, absorbing, info and the reward's
        inputs, which :meth:`rewards_of` turns into rewards (now or after many steps: a collector
        computes a whole batch's rewards in one pass, off the path from observation to action)."""
        fell, state = self._proprioception_step(action, reward_state=True)
        # _read() made fresh arrays this step: no copies needed but for the mutable command state
        info: dict[str, Any] = {"fell": fell, "lin_vel": self._lin_vel, "ang_vel": self._ang_vel,
                                "command": self.command.copy(),
                                "command_age": self.command_age.copy()}
        self._domain_randomisation_step()
        return self._observe(), fell, info, (state, self.penalty_factor)

    def rewards_of(self, reward_inputs: list[tuple[LocoState, float]]
                   ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Rewards of the steps :meth:`advance_all` returned the inputs of, in their order
        (rows of each step's environments one after the other), and ``{"reward_terms": (M, K)}``
        with the weighted terms in :data:`REWARD_TERM_NAMES` order (Table 3)."""
        states, factors = zip(*reward_inputs)
        if len(set(factors)) > 1:  # the schedule moved within the batch: one pass per factor
            parts = [self.rewards_of([item]) for item in reward_inputs]
            return (np.concatenate([r for r, _ in parts]),
                    {"reward_terms": np.concatenate([i["reward_terms"] for _, i in parts])})
        state = states[0] if len(states) == 1 else LocoState.concatenate(states)
        terms = np.stack(list(reward_terms(state, self.cfg.reward, factors[0]).values()),
                         axis=1)  # (M, len(REWARD_TERM_NAMES))
        reward = terms.sum(axis=1)
        if self.cfg.reward.only_positive:
            reward = np.maximum(reward, 0.0)
        return reward, {"reward_terms": terms}

    # ------------------------------------------------------------------ internals
    def _step_physics(self, action: np.ndarray) -> np.ndarray:
        """Clip the normalised joint action, step the physics one control period, read the
        state; returns the clipped action."""
        # np.clip's result from two ufuncs, without its dispatch (called every step)
        action = np.minimum(np.maximum(np.asarray(action, dtype=np.float64).reshape(
            self.n_envs, 12), self._act_low), self._act_high)
        self._ctrl[:] = self.ix.home_ctrl + self.cfg.sim.action_scale * action
        self.batch.step(nstep=self.cfg.sim.n_substeps)
        if self._warnings.any():
            self._refuse_warned()
        self._read()
        self.command_age += 1
        return action

    def _refuse_warned(self) -> None:
        """Raise :class:`UnstableSimulation` for the first environment MuJoCo warned in since
        its reset. MuJoCo resets a simulation whose position, velocity or acceleration turned
        NaN, infinite or huge and steps on, so without this the blow-up would pass as falls."""
        env, kind = (int(i) for i in np.argwhere(self._warnings)[0])
        name = mujoco.mjtWarning(kind).name
        sim = self.cfg.sim
        raise UnstableSimulation(
            f"the simulation became unstable: MuJoCo warned {name} ({WARNING_TEXT.get(name, '')})"
            f" in environment {env} of {self.n_envs}; check the simulation options "
            f"(sim.timestep={sim.timestep:g}, sim.kp={sim.kp:g}, sim.kd={sim.kd:g}, "
            f"sim.action_scale={sim.action_scale:g}): a smaller timestep or softer gains")

    def _proprioception_step(self, action: np.ndarray, reward_state: bool
                             ) -> tuple[np.ndarray, LocoState | None]:
        """One control step of the robot, shared by every Go1 task: clip the joint action, step
        the physics, update what the next observation needs (air times, contacts, last action,
        joint velocities). Returns the fall flags and, with ``reward_state``, the inputs of
        Table 3's rewards (a task that pays other rewards skips building them)."""
        action = self._step_physics(action)
        contact = self._contact
        contact_filt = contact | self.last_contact
        state = None
        if reward_state:
            first_contact = (self.air_time > 0) & contact_filt
        self.air_time += self._dt
        if reward_state:
            state = LocoState(
                lin_vel=self._lin_vel, ang_vel=self._ang_vel, gravity=self._gravity,
                height=self._height, joint_pos=self._joint_pos,
                joint_acc=(self._joint_vel - self.prev_joint_vel) / self._dt,
                torques=self._torque, action=action, last_action=self.last_action,
                first_contact=first_contact, air_time=self.air_time.copy(), contact=contact,
                self_collision=self._self_contact, command=self.command.copy(),
                joint_low=self.ix.joint_low, joint_high=self.ix.joint_high)
        self.air_time *= ~contact_filt
        self.last_contact = contact
        self.prev_joint_vel = self._joint_vel.copy()
        self.last_action = action
        return self._fell(), state

    def _fell(self) -> np.ndarray:
        return (self._height < self.cfg.fall_height) | (-self._gravity[:, 2] < self.cfg.fall_tilt_cos)

    def _draw_push_interval(self, n: int) -> np.ndarray:
        return self._rng.uniform(0.5, 1.5, n) * self._push_steps

    def _resample_commands(self, idx: np.ndarray) -> None:
        if len(idx) == 0:
            return
        cmd = self._rng.uniform(self._command_low, self._command_high, size=(len(idx), 3))
        zero = self._rng.random(len(idx)) < self.cfg.randomization.zero_command_prob
        cmd[zero] = 0.0
        self.command[idx] = cmd
        self.command_age[idx] = 0

    def _domain_randomisation_step(self) -> None:
        """Section 4.1: commands resampled within episodes, pushes of the trunk's velocity."""
        stale = self.command_age >= self._command_steps
        if stale.any():
            self._resample_commands(np.flatnonzero(stale))
        rand = self.cfg.randomization
        if rand.push_velocity > 0:
            self._next_push -= 1
            due = np.flatnonzero(self._next_push <= 0)
            if len(due):  # (no draws for none: the generator's stream is the same)
                self._qvel[due, 0:2] += self._rng.uniform(-rand.push_velocity,
                                                          rand.push_velocity, (len(due), 2))
                self._next_push[due] = self._draw_push_interval(len(due))

    def _read(self) -> None:
        qpos, sens = self._qpos.copy(), self._sensors.copy()
        self._torque = self._actuator_force.copy()
        self._joint_pos = qpos[:, 7:]
        self._joint_vel = self._qvel[:, 6:].copy()
        self._height = qpos[:, 2]
        self._gravity = projected_gravity(qpos[:, 3:7])
        self._lin_vel = sens[:, self.ix.velocimeter]
        self._ang_vel = sens[:, self.ix.gyro]
        self._contact = sens[:, self.ix.touch] > self.cfg.contact_force_threshold
        self._self_contact = sens[:, self.ix.self_contact] > 0

    def _observe(self) -> np.ndarray:
        return np.concatenate([
            self._joint_pos - self.ix.home_qpos[7:], self._joint_vel, self._lin_vel,
            self._ang_vel, self._gravity, self._height[:, None], self._contact.astype(np.float64),
            self.air_time, self.command, self.last_action], axis=1)

    def stop(self) -> None:
        pass

    def close(self) -> None:
        pass


def check_command_range(command: np.ndarray, trained: CommandRange) -> None:
    """Refuse commands outside the range a policy was trained on, naming the offending value."""
    for j, name in enumerate(("vx", "vy", "wz")):
        lo, hi = getattr(trained, name)
        bad = (command[:, j] < lo - 1e-9) | (command[:, j] > hi + 1e-9)
        if np.any(bad):
            raise ValueError(f"command {name}={command[bad][0, j]:.3f} is outside the range the "
                             f"policy was trained for [{lo}, {hi}]")
