"""MuJoCo physics of the Fetch robot: model loading, mocap control, substeps,
site positions and velocities. Knows nothing of goals or rewards.

Mirrors gymnasium-robotics v4 (`fetch_env.MujocoFetchEnv`, `robot_env.py`,
`utils/mujoco_utils.py`) operation for operation, so that the same action
sequence from the same state gives the same trajectory.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
import importlib.util

import mujoco
import numpy as np

from .sizes import observation_size

N_SUBSTEPS = 20          # mj_step calls per env step (reference n_substeps)
ACTION_SCALE = 0.05      # metres of mocap displacement per unit action
GRIPPER_ROTATION = np.array([1.0, 0.0, 1.0, 0.0])  # fixed end-effector quaternion
SETUP_OFFSET = np.array([-0.498, 0.005, -0.431])   # _env_setup gripper target offset
SETUP_STEPS = 10         # settle steps of _env_setup


def fetch_assets_dir() -> str:
    """Directory of the Fetch MJCF files shipped (as data) by gymnasium-robotics.

    Found with importlib.util.find_spec, which locates the package without
    importing it (none of gymnasium_robotics's code runs). The environment
    variable GARGAML_FETCH_ASSETS overrides the directory.
    """
    env_dir = os.environ.get("GARGAML_FETCH_ASSETS")
    if env_dir:
        return env_dir
    spec = importlib.util.find_spec("gymnasium_robotics")  # locates, does not import
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("gymnasium_robotics (which ships the Fetch assets) is not installed")
    path = os.path.join(list(spec.submodule_search_locations)[0], "envs", "assets", "fetch")
    if not os.path.isfile(os.path.join(path, "robot.xml")):
        raise FileNotFoundError(f"Fetch assets not found under {path}")
    return path


@dataclass
class ModelSetup:
    """A loaded, set-up model and the reference's post-settle initial state."""

    model: mujoco.MjModel
    xml: str
    initial_time: float
    initial_qpos: np.ndarray
    initial_qvel: np.ndarray
    initial_gripper_xpos: np.ndarray
    object_height: float | None
    extra: dict = field(default_factory=dict)


def _set_joint_qpos(model, data, name, value):
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    if jid < 0:
        raise KeyError(name)
    adr = model.jnt_qposadr[jid]
    jtype = model.jnt_type[jid]
    n = 7 if jtype == mujoco.mjtJoint.mjJNT_FREE else 4 if jtype == mujoco.mjtJoint.mjJNT_BALL else 1
    data.qpos[adr:adr + n] = value


def load_setup(xml_name: str, initial_qpos: dict, gripper_extra_height: float) -> ModelSetup:
    """Load `xml_name` and run the reference's `_env_setup` on a fresh MjData."""
    path = os.path.join(fetch_assets_dir(), xml_name)
    model = mujoco.MjModel.from_xml_path(path)
    data = mujoco.MjData(model)
    for name, value in initial_qpos.items():
        _set_joint_qpos(model, data, name, value)
    # reset_mocap_welds: neutral weld relpose, then forward
    for i in range(model.neq):
        if model.eq_type[i] == mujoco.mjtEq.mjEQ_WELD:
            model.eq_data[i, :7] = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    mujoco.mj_forward(model, data)
    mujoco.mj_forward(model, data)
    grip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "robot0:grip")
    mocap_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "robot0:mocap")
    mid = model.body_mocapid[mocap_body]
    target = SETUP_OFFSET + np.array([0.0, 0.0, gripper_extra_height]) + data.site_xpos[grip]
    data.mocap_pos[mid] = target
    data.mocap_quat[mid] = GRIPPER_ROTATION
    for _ in range(SETUP_STEPS):
        mujoco.mj_step(model, data, nstep=N_SUBSTEPS)
    obj = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "object0")
    return ModelSetup(
        model=model,
        xml=path,
        initial_time=float(data.time),
        initial_qpos=data.qpos.copy(),
        initial_qvel=data.qvel.copy(),
        initial_gripper_xpos=data.site_xpos[grip].copy(),
        object_height=float(data.site_xpos[obj][2]) if obj >= 0 else None,
    )


def _mocap_weld(model) -> tuple[int, int]:
    """(mocap id, body id) of the weld between the mocap and the gripper body (-1, -1 if none):
    what reset_mocap2body_xpos reads."""
    mocap_id, weld_body = -1, -1
    for i in range(model.neq):
        if model.eq_type[i] != mujoco.mjtEq.mjEQ_WELD:
            continue
        b1, b2 = int(model.eq_obj1id[i]), int(model.eq_obj2id[i])
        if model.body_mocapid[b1] != -1:
            mocap_id, weld_body = int(model.body_mocapid[b1]), b2
        else:
            mocap_id, weld_body = int(model.body_mocapid[b2]), b1
    return mocap_id, weld_body


class FetchPhysics:
    """One MjData of a (shared) set-up Fetch model, with cached ids and buffers.

    `obs` is a preallocated observation buffer in the reference layout:
    Reach (10): grip_pos 3, gripper_state 2, grip_velp 3, gripper_vel 2;
    object tasks (25): grip_pos 3, object_pos 3, object_rel_pos 3,
    gripper_state 2, object_rot 3 (euler), object_velp 3 (relative to the
    gripper), object_velr 3, grip_velp 3, gripper_vel 2. Velocities are
    multiplied by dt = 0.04 (the reference's dt scaling).
    """

    def __init__(self, setup: ModelSetup, block_gripper: bool):
        m = setup.model
        self.setup = setup
        self.model = m
        self.data = mujoco.MjData(m)
        self.block_gripper = bool(block_gripper)
        self.n_substeps = N_SUBSTEPS
        self.dt = N_SUBSTEPS * float(m.opt.timestep)
        self._find_ids()
        # buffers
        self.obs_size = observation_size(self.has_object)
        self.obs = np.zeros(self.obs_size)
        self._jacp = np.zeros((3, m.nv))
        self._jacp_obj = np.zeros((3, m.nv))
        self._jacr_obj = np.zeros((3, m.nv))
        self._v3 = np.zeros(3)
        self._xquat = np.zeros(4)
        self._state_spec = mujoco.mjtState.mjSTATE_INTEGRATION
        self._state_size = mujoco.mj_stateSize(m, self._state_spec)
        self._bind_views()
        self.reset()

    def _find_ids(self) -> None:
        """Sites, the object joint, the mocap weld, the fingers and the actuators of the model."""
        m = self.model
        self.grip_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "robot0:grip")
        self.obj_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "object0")
        self.has_object = self.obj_site >= 0
        if self.has_object:
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "object0:joint")
            self.obj_qadr = int(m.jnt_qposadr[jid])
        self.mocap_id, self.weld_body = _mocap_weld(m)
        # robot joints (names starting with "robot"); the last two are the fingers
        robot = [j for j in range(m.njnt)
                 if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) or "").startswith("robot")]
        self.finger_qadr = np.array([m.jnt_qposadr[j] for j in robot[-2:]])
        self.finger_dadr = np.array([m.jnt_dofadr[j] for j in robot[-2:]])
        fq = [int(a) for a in self.finger_qadr]
        self._fq0, self._fq1 = fq
        fd = [int(a) for a in self.finger_dadr]
        self._fd0, self._fd1 = fd
        # position actuators: ctrl[i] = qpos[adr_i] + gripper action
        self.nu = int(m.nu)
        self.act_qadr = [int(m.jnt_qposadr[m.actuator_trnid[i, 0]]) for i in range(m.nu)]
        self.act_is_pos = [int(m.actuator_biastype[i]) != 0 for i in range(m.nu)]

    def _bind_views(self) -> None:
        """Views into MjData read and written every step (stable for the life of the MjData)."""
        d = self.data
        self._qpos = d.qpos
        self._qvel = d.qvel
        self._site_xpos = d.site_xpos
        self._mocap_pos = d.mocap_pos[self.mocap_id]
        self._mocap_quat = d.mocap_quat[self.mocap_id]
        self._body_xpos = d.xpos[self.weld_body]
        self._body_xquat = d.xquat[self.weld_body]
        self._grip_xpos = d.site_xpos[self.grip_site]
        if self.has_object:
            self._obj_xpos = d.site_xpos[self.obj_site]
            self._obj_xmat = d.site_xmat[self.obj_site]

    # ------------------------------------------------------------------ reset
    def reset(self, object_xy=None) -> None:
        """The reference `_reset_sim`: back to the post-settle state, object moved."""
        m, d, s = self.model, self.data, self.setup
        mujoco.mj_resetData(m, d)
        d.time = s.initial_time
        d.qpos[:] = s.initial_qpos
        d.qvel[:] = s.initial_qvel
        if object_xy is not None:
            d.qpos[self.obj_qadr:self.obj_qadr + 2] = object_xy
        mujoco.mj_forward(m, d)

    # ---------------------------------------------------------------- control
    def apply_action(self, action) -> None:
        """Mocap target and gripper ctrl from a clipped action ([4], in [-1, 1])."""
        # reset_mocap2body_xpos, then add the delta (as mocap_set_action)
        mp = self._mocap_pos
        bp = self._body_xpos
        s = ACTION_SCALE
        mp[0] = bp[0] + action[0] * s
        mp[1] = bp[1] + action[1] * s
        mp[2] = bp[2] + action[2] * s
        mq = self._mocap_quat
        bq = self._body_xquat
        mq[0] = bq[0] + 1.0
        mq[1] = bq[1]
        mq[2] = bq[2] + 1.0
        mq[3] = bq[3]
        if self.nu:
            g = 0.0 if self.block_gripper else float(action[3])
            ctrl = self.data.ctrl
            qpos = self._qpos
            for i in range(self.nu):
                ctrl[i] = qpos[self.act_qadr[i]] + g if self.act_is_pos[i] else g

    def step(self) -> None:
        """n_substeps mj_steps in one call, then the blocked-gripper callback."""
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps)
        if self.block_gripper:
            self._qpos[self._fq0] = 0.0
            self._qpos[self._fq1] = 0.0
            mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------ observation
    def grip_pos(self) -> np.ndarray:
        return self._grip_xpos

    def achieved_goal(self) -> np.ndarray:
        """View of the achieved goal: the object site (object tasks) or the grip site."""
        return self._obj_xpos if self.has_object else self._grip_xpos

    def compute_obs(self) -> np.ndarray:
        """Fill (and return) `self.obs` from the current MjData."""
        m, d, o = self.model, self.data, self.obs
        dt = self.dt
        qvel = self._qvel
        qpos = self._qpos
        jacp = self._jacp
        mujoco.mj_jacSite(m, d, jacp, None, self.grip_site)
        gv = np.dot(jacp, qvel, out=self._v3)
        gv *= dt
        g = self._grip_xpos
        if not self.has_object:
            o[0:3] = g
            o[3] = qpos[self._fq0]
            o[4] = qpos[self._fq1]
            o[5:8] = gv
            o[8] = qvel[self._fd0] * dt
            o[9] = qvel[self._fd1] * dt
            return o
        p = self._obj_xpos
        o[0:3] = g
        o[3:6] = p
        np.subtract(p, g, out=o[6:9])
        o[9] = qpos[self._fq0]
        o[10] = qpos[self._fq1]
        # mat2euler of the object site's rotation matrix (rotations.mat2euler)
        x = self._obj_xmat
        cy = math.sqrt(x[8] * x[8] + x[5] * x[5])
        if cy > _EPS4:
            o[11] = -math.atan2(x[5], x[8])
            o[12] = -math.atan2(-x[2], cy)
            o[13] = -math.atan2(x[1], x[0])
        else:
            o[11] = 0.0
            o[12] = -math.atan2(-x[2], cy)
            o[13] = -math.atan2(-x[3], x[4])
        jp, jr = self._jacp_obj, self._jacr_obj
        mujoco.mj_jacSite(m, d, jp, jr, self.obj_site)
        ov = o[14:17]
        np.dot(jp, qvel, out=ov)
        ov *= dt
        ov -= gv
        orv = o[17:20]
        np.dot(jr, qvel, out=orv)
        orv *= dt
        o[20:23] = gv
        o[23] = qvel[self._fd0] * dt
        o[24] = qvel[self._fd1] * dt
        return o

    # ------------------------------------------------------------------ state
    def get_state(self) -> np.ndarray:
        """Full integration state (qpos, qvel, act, mocap, ctrl, warmstart, time...)."""
        st = np.empty(self._state_size)
        mujoco.mj_getState(self.model, self.data, st, self._state_spec)
        return st


_EPS4 = np.finfo(np.float64).eps * 4.0
