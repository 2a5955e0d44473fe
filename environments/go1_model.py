"""The Unitree Go1 of MuJoCo Menagerie, loaded through ``mujoco_menagerie`` and edited with MjSpec.

:class:`Go1SimConfig` holds every simulation option (timestep, control rate, PD gains, contact set,
solver). The same config is stored with a trained locomotion policy and checked when the policy is
deployed, so training and deployment simulate the same robot.
"""
from __future__ import annotations

import dataclasses
import os
from typing import Callable, Literal

import mujoco
import numpy as np

from foundation.config import require
from foundation.errors import HiqarlError

FEET = ("FR", "FL", "RR", "RL")
"""Menagerie foot geom/site names, in the order of the actuator groups."""


class Go1ModelNotFound(HiqarlError, RuntimeError):
    """The Menagerie Go1 could not be found locally nor downloaded."""


@dataclasses.dataclass(frozen=True)
class Go1SimConfig:
    """Simulation options of the Go1, identical in training and deployment."""

    timestep: float = 0.004
    """Physics step (s). MuJoCo Playground's Go1 uses 0.004 s (the paper gives none)."""
    control_dt: float = 0.02
    """Control period (s): 50 Hz (the paper does not give it: docs/deviations.md)."""
    kp: float = 35.0
    """Position-actuator stiffness (N m / rad); Playground's Go1 value (Menagerie ships 100)."""
    kd: float = 0.5
    """Joint damping (N m s / rad) on every actuated joint; Playground's value (Menagerie: 2)."""
    action_scale: float = 0.5
    """Joint target = home pose + action_scale * action (rad); Playground uses 0.5 with kp 35."""
    contacts: Literal["feet", "full"] = "feet"
    """'feet': only foot-floor contacts (fast; Playground). 'full': every Menagerie collision geom."""
    cone: Literal["pyramidal", "elliptic"] = "pyramidal"
    """Friction cone. Pyramidal (Playground's) steps faster than Menagerie's elliptic cone
    (docs/performance.md)."""
    impratio: float = 1.0
    """Frictional-to-normal impedance ratio (Menagerie ships 100 with the elliptic cone)."""
    iterations: int = 10
    """Constraint-solver iterations per step."""

    def validate(self) -> None:
        require(self.timestep > 0, f"timestep={self.timestep} must be > 0")
        require(self.control_dt > 0, f"control_dt={self.control_dt} must be > 0")
        ratio = self.control_dt / self.timestep
        require(abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1,
                f"control_dt={self.control_dt} must be a whole multiple of timestep={self.timestep}")
        require(self.kp > 0 and self.kd >= 0, f"kp={self.kp} must be > 0 and kd={self.kd} >= 0")
        require(self.action_scale > 0, f"action_scale={self.action_scale} must be > 0")
        require(self.iterations >= 1, f"iterations={self.iterations} must be >= 1")

    @property
    def n_substeps(self) -> int:
        return int(round(self.control_dt / self.timestep))


def go1_spec() -> mujoco.MjSpec:
    """The Menagerie Go1 scene as an editable MjSpec (downloaded on first use)."""
    try:
        import mujoco_menagerie
        return mujoco_menagerie.get("unitree_go1").spec("scene")
    except Exception as err:  # MenagerieError, DownloadError, OSError: one clear message
        root = os.environ.get("MENAGERIE_ROOT")
        where = f"MENAGERIE_ROOT={root}" if root else "MENAGERIE_ROOT is not set"
        raise Go1ModelNotFound(
            f"cannot load the Menagerie 'unitree_go1' model ({where}): {err}. Either let "
            "mujoco_menagerie download it (needs internet: mujoco_menagerie.prefetch(['unitree_go1']))"
            " or set MENAGERIE_ROOT to a folder that holds unitree_go1/ (offline machines: "
            "MENAGERIE_ROOT=../shared/menagerie)") from err


def apply_sim_config(spec: mujoco.MjSpec, sim: Go1SimConfig) -> mujoco.MjSpec:
    """Edit ``spec`` in place: solver, gains, damping, contact set and the observation sensors."""
    sim.validate()
    spec.option.timestep = sim.timestep
    spec.option.iterations = sim.iterations
    spec.option.ls_iterations = max(4, sim.iterations)
    spec.option.cone = (mujoco.mjtCone.mjCONE_PYRAMIDAL if sim.cone == "pyramidal"
                        else mujoco.mjtCone.mjCONE_ELLIPTIC)
    spec.option.impratio = sim.impratio
    for act in spec.actuators:
        act.gainprm[0] = sim.kp
        act.biasprm[1] = -sim.kp
    for joint in spec.joints:
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            joint.damping = [sim.kd, 0.0, 0.0]
    if sim.contacts == "feet":
        for geom in spec.geoms:
            if geom.name not in FEET + ("floor",):
                geom.contype = 0
                geom.conaffinity = 0
    # IMU of section 4.1: velocimeter and gyro at the trunk's imu site; touch sensors at the feet.
    spec.add_sensor(name="velocimeter", type=mujoco.mjtSensor.mjSENS_VELOCIMETER,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="imu")
    spec.add_sensor(name="gyro", type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="imu")
    for foot in FEET:
        spec.add_sensor(name=f"{foot}_touch", type=mujoco.mjtSensor.mjSENS_TOUCH,
                        objtype=mujoco.mjtObj.mjOBJ_SITE, objname=foot)
    # Self-collision (Table 3): number of contacts with both geoms in the robot's subtree.
    add_contact_sensor(spec, "self_contact", "trunk", mujoco.mjtObj.mjOBJ_XBODY,
                       "trunk", mujoco.mjtObj.mjOBJ_XBODY)
    return spec


def add_contact_sensor(spec: mujoco.MjSpec, name: str, obj: str, objtype: mujoco.mjtObj,
                       ref: str, reftype: mujoco.mjtObj) -> None:
    """A contact sensor counting contacts between ``obj`` and ``ref`` (XBODY means subtree)."""
    sensor = spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=objtype,
                             objname=obj, reftype=reftype, refname=ref)
    sensor.intprm[0] = 1  # data: 'found', the number of matching contacts
    sensor.intprm[2] = 1  # num: one slot


def build_go1_model(sim: Go1SimConfig,
                    edit: Callable[[mujoco.MjSpec], None] | None = None) -> mujoco.MjModel:
    """Compile the Go1 with ``sim`` applied; ``edit(spec)`` may then add a task's bodies."""
    spec = apply_sim_config(go1_spec(), sim)
    if edit is not None:
        edit(spec)
    return spec.compile()


@dataclasses.dataclass(frozen=True)
class Go1Indices:
    """Addresses into qpos/qvel/sensordata and geom ids used by the tasks."""

    home_qpos: np.ndarray
    home_ctrl: np.ndarray
    ctrl_low: np.ndarray
    ctrl_high: np.ndarray
    joint_low: np.ndarray
    joint_high: np.ndarray
    velocimeter: slice
    gyro: slice
    touch: np.ndarray
    self_contact: int
    floor_geom: int

    @staticmethod
    def of(model: mujoco.MjModel) -> "Go1Indices":
        key = model.key("home")
        def sensor_slice(name: str) -> slice:
            s = model.sensor(name)
            return slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))
        hinge = model.jnt_type == mujoco.mjtJoint.mjJNT_HINGE
        return Go1Indices(
            home_qpos=key.qpos.copy(), home_ctrl=key.ctrl.copy(),
            ctrl_low=model.actuator_ctrlrange[:, 0].copy(),
            ctrl_high=model.actuator_ctrlrange[:, 1].copy(),
            joint_low=model.jnt_range[hinge, 0].copy(), joint_high=model.jnt_range[hinge, 1].copy(),
            velocimeter=sensor_slice("velocimeter"), gyro=sensor_slice("gyro"),
            touch=np.array([model.sensor(f"{f}_touch").adr[0] for f in FEET]),
            self_contact=int(model.sensor("self_contact").adr[0]),
            floor_geom=model.geom("floor").id,
        )
