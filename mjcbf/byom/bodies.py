"""Agents of a user's model: which bodies, their joints, mass and actuators."""

from __future__ import annotations

import fnmatch
from typing import Sequence

import mujoco
import numpy as np

from ..errors import MjcbfError
from .geometry import AXIS_TOL, collides
from .world import Binding, subtree


def select_bodies(model: mujoco.MjModel, which: str | Sequence[str], field: str) -> list[int]:
    """Body ids matching a glob on body names (in body order), or of a list of
    names (in list order); ``field`` names the argument in errors."""
    names = [model.body(b).name for b in range(model.nbody)]
    if isinstance(which, str):
        return [b for b in range(1, model.nbody) if fnmatch.fnmatchcase(names[b], which)]
    out = []
    for nm in which:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, nm)
        if b <= 0:
            raise MjcbfError(f"{field}: model has no body {nm!r}")
        out.append(b)
    return out


def bind(model, data, b: int, acts, M: np.ndarray, u_max: float) -> Binding:
    """The :class:`Binding` of body ``b``: x/y slide joints (a hinge about z
    allowed) on a static parent, or one free joint; its actuators ``acts``
    ``(ax, ay)`` or the motors found on its joints (none for a free body:
    forces); ``M`` (nv, nv) is the mass matrix at ``data``; the actuators'
    ctrlrange must reach ``u_max`` [m/s^2]."""
    name = model.body(b).name
    where = f"agents: body {name!r}"
    j0, nj = int(model.body_jntadr[b]), int(model.body_jntnum[b])
    joints = list(range(j0, j0 + nj)) if nj > 0 else []
    types = [int(model.jnt_type[j]) for j in joints]
    free = types == [int(mujoco.mjtJoint.mjJNT_FREE)]
    if free:
        qpos = np.array([model.jnt_qposadr[joints[0]] + c for c in (0, 1)], dtype=np.int64)
        qvel = np.array([model.jnt_dofadr[joints[0]] + c for c in (0, 1)], dtype=np.int64)
        jx = jy = joints[0]
    else:
        if model.body_weldid[model.body_parentid[b]] != 0:
            raise MjcbfError(f"{where}: its parent must be static (welded to the world)")
        found = {}
        for j, t in zip(joints, types):
            axis = data.xaxis[j]
            if t == mujoco.mjtJoint.mjJNT_SLIDE and abs(axis[0] - 1) < AXIS_TOL:
                found["x"] = j
            elif t == mujoco.mjtJoint.mjJNT_SLIDE and abs(axis[1] - 1) < AXIS_TOL:
                found["y"] = j
            elif not (t == mujoco.mjtJoint.mjJNT_HINGE and abs(abs(axis[2]) - 1) < AXIS_TOL):
                raise MjcbfError(f"{where}: joint {model.joint(j).name or j!r} is not an x/y "
                                 f"slide or a hinge about z")
        if set(found) != {"x", "y"}:
            raise MjcbfError(f"{where}: needs slide joints along world x and y, or one free joint")
        jx, jy = found["x"], found["y"]
        qpos = np.array([model.jnt_qposadr[jx], model.jnt_qposadr[jy]], dtype=np.int64)
        qvel = np.array([model.jnt_dofadr[jx], model.jnt_dofadr[jy]], dtype=np.int64)
    mass = np.array([M[d, d] for d in qvel])
    ctrl = np.full(2, -1, dtype=np.int64)
    scale = np.zeros(2)
    if acts is not None or not free:
        ids = actuators_of(model, name, acts, (jx, jy), free)
        for c, a in enumerate(ids):
            gain = motor_gain(model, a, f"actuators: {model.actuator(a).name!r}")
            gear = float(model.actuator_gear[a, c if free else 0])
            if gain * gear == 0.0 or not np.isfinite(gain * gear):
                label = repr(model.actuator(a).name) if model.actuator(a).name else f"#{a}"
                raise MjcbfError(f"actuators: {label}: gain x gear is {gain * gear:g}: cannot "
                                 f"drive body {name!r} along world {'xy'[c]}")
            ctrl[c] = model.actuator_ctrladr[a]
            scale[c] = mass[c] / (gain * gear)
            if model.actuator_ctrllimited[a]:
                need = u_max * abs(scale[c])
                lo, hi = model.actuator_ctrlrange[a]
                if lo > -need + 1e-12 or hi < need - 1e-12:
                    raise MjcbfError(f"actuators: {model.actuator(a).name!r}: ctrlrange "
                                     f"[{lo:g}, {hi:g}] cannot reach u_max = {u_max:g} m/s^2 "
                                     f"(needs +-{need:g})")
    sub = set(subtree(model, b).tolist())
    geoms = np.array([g for g in range(model.ngeom)
                      if model.geom_bodyid[g] in sub and collides(model, g)], dtype=np.int64)
    if len(geoms) == 0:
        raise MjcbfError(f"{where}: has no collision geom")
    offset = data.xpos[b, :2] - data.qpos[qpos]
    return Binding(b, name, free, qpos, qvel, offset, mass, ctrl, scale, geoms)


def actuators_of(model, name: str, acts, joints: tuple[int, int], free: bool) -> list[int]:
    """Actuator ids driving x and y of agent ``name``."""
    if acts is not None:
        ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in acts]
        for a, i in zip(acts, ids):
            if i < 0:
                raise MjcbfError(f"actuators: model has no actuator {a!r}")
    else:
        ids = []
        for j in joints:
            on = [a for a in range(model.nu)
                  if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                  and model.actuator_trnid[a, 0] == j]
            if len(on) != 1:
                raise MjcbfError(f"actuators: body {name!r}: expected one actuator on joint "
                                 f"{model.joint(j).name or j!r}, found {len(on)} "
                                 f"(give actuators=[(ax, ay), ...])")
            ids.append(on[0])
    for c, (a, j) in enumerate(zip(ids, joints)):
        gear = model.actuator_gear[a]
        ok = model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and \
            model.actuator_trnid[a, 0] == j
        if free:  # a force along world x (c = 0) or y (c = 1) only
            ok = ok and gear[c] != 0 and not np.any(np.delete(gear, c))
        if not ok:
            raise MjcbfError(f"actuators: {model.actuator(a).name!r} does not drive body "
                             f"{name!r} along world {'xy'[c]}")
    return ids


def motor_gain(model, a: int, where: str) -> float:
    """Force per unit ``ctrl`` (before gear) of a fixed-gain, bias-free actuator."""
    if model.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_NONE or \
            model.actuator_gaintype[a] != mujoco.mjtGain.mjGAIN_FIXED or \
            model.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_NONE:
        raise MjcbfError(f"{where}: must be a motor (no dynamics, fixed gain, no bias)")
    for field in ("actuator_delay", "actuator_damping"):
        if hasattr(model, field) and float(getattr(model, field)[a]) != 0.0:
            raise MjcbfError(f"{where}: {field[9:]} must be 0")
    return float(model.actuator_gainprm[a, 0])
