"""Safety-filter a MuJoCo model that mjcbf did not build.

The MJCF below is a user's own: four sphere agents and two cylinder agents on
x/y slide joints (motors; the cylinders' gear is not their mass), two sphere
agents with free joints (driven by forces), a static box and a floor plane.
:func:`mjcbf.attach` reads the agents, their radii, actuators and the box
from the compiled model; every agent swaps to the antipode of its start
under a plain P-controller nominal, filtered by CBF-VO, and MuJoCo's own
contacts are counted.

    python examples/own_mjcf.py
"""

from __future__ import annotations

import math
import sys

import mujoco
import numpy as np

import mjcbf
from mjcbf.sim.contacts import ContactMonitor

N_AGENTS = 8
CIRCLE = 3.0     # m
HEIGHT = 0.5     # m, centre height of every agent


def agent_xml(i: int) -> tuple[str, str]:
    """Body and actuator XML of agent ``i``."""
    a = 2.0 * math.pi * i / N_AGENTS
    x, y = CIRCLE * math.cos(a), CIRCLE * math.sin(a)
    name = f"agent_{i}"
    if i in (6, 7):  # free bodies: force through xfrc_applied
        body = (f'<body name="{name}" pos="{x:.4f} {y:.4f} {HEIGHT}"><freejoint/>'
                f'<geom type="sphere" size="0.3" mass="1.5"/></body>')
        return body, ""
    if i in (4, 5):  # cylinders, mass 2, gear 1
        geom = '<geom type="cylinder" size="0.35 0.3" mass="2"/>'
        gear, ctrl = 1.0, 3.0
    else:
        geom = '<geom type="sphere" size="0.3" mass="1"/>'
        gear, ctrl = 1.0, 1.0
    body = (f'<body name="{name}" pos="{x:.4f} {y:.4f} {HEIGHT}">'
            f'<joint name="{name}_x" type="slide" axis="1 0 0"/>'
            f'<joint name="{name}_y" type="slide" axis="0 1 0"/>{geom}</body>')
    acts = "".join(f'<motor name="{name}_a{c}" joint="{name}_{c}" gear="{gear}" '
                   f'ctrlrange="-{ctrl} {ctrl}"/>' for c in "xy")
    return body, acts


def model_xml() -> str:
    parts = [agent_xml(i) for i in range(N_AGENTS)]
    return f"""<mujoco model="own">
  <option timestep="0.02" gravity="0 0 0" integrator="Euler"/>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.1" contype="2" conaffinity="2"/>
    <geom name="crate" type="box" size="0.4 0.25 0.5" pos="0.9 -0.4 0.5" euler="0 0 20"/>
    {''.join(b for b, _ in parts)}
  </worldbody>
  <actuator>{''.join(a for _, a in parts)}</actuator>
</mujoco>"""


def nominal(world: mjcbf.World, P: np.ndarray, V: np.ndarray) -> np.ndarray:
    """A P-controller on velocity towards the goal, |u| <= u_max (ignores everyone)."""
    e = world.goal - P
    dist = np.linalg.norm(e, axis=1, keepdims=True)
    v_des = e / np.maximum(dist, 1e-9) * np.minimum(1.0, np.sqrt(dist))
    u = 2.0 * (v_des - V)
    norm = np.linalg.norm(u, axis=1, keepdims=True)
    return u * np.minimum(1.0, 1.0 / np.maximum(norm, 1e-12))


def run(use_filter: bool = True, seconds: float = 30.0) -> dict:
    model = mujoco.MjModel.from_xml_string(model_xml())
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    starts = np.array([data.body(f"agent_{i}").xpos[:2] for i in range(N_AGENTS)])
    world = mjcbf.attach(model, agents="agent_*", goals=-starts, data=data)
    f = mjcbf.SafetyFilter(world, method="cbfvo")
    monitor = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms)
    steps = round(seconds / model.opt.timestep)
    for _ in range(steps):
        _, P, V = world.read(data)
        U = nominal(world, P, V)
        if use_filter:
            U, _ = f.filter(data, U)
        f.apply(data, U)
        mujoco.mj_step(model, data)
        monitor.update(data)
        if np.all(world.at_goal(world.read(data)[1])):
            break
    mujoco.mj_forward(model, data)
    monitor.update(data)
    rep = monitor.report
    return {"contacts": rep.collisions + rep.obstacle_collisions,
            "at_goal": int(np.sum(world.at_goal(world.read(data)[1]))),
            "time": float(data.time), "radius": world.radius.tolist(),
            "obstacles": [o.shape for o in world.scene.obstacles]}


def main() -> int:
    for use in (False, True):
        r = run(use)
        print(f"{'with' if use else 'without'} filter: {r['contacts']} contact onsets, "
              f"{r['at_goal']}/{N_AGENTS} at goal after {r['time']:.2f} s")
    print(f"radii {r['radius']}, obstacles {r['obstacles']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
