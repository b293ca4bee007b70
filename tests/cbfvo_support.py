"""Scenes and states shared by the CBF-VO controller tests."""

import mujoco
import numpy as np

from mjcbf.scenefile import load_scene


def random_agents(n=60, box=30.0, seed=0):
    """``[[agents]]`` entries of ``n`` discs (radius 0.5 m) at least 1.3 m
    apart in a ``box`` square (m), with random goals."""
    rng = np.random.default_rng(seed)
    pts = []
    while len(pts) < n:
        p = rng.uniform(-box / 2, box / 2, size=2)
        if all(np.linalg.norm(p - q) > 1.3 for q in pts):
            pts.append(p)
    goals = rng.uniform(-box / 2, box / 2, size=(n, 2))
    return [{"position": list(map(float, p)), "goal": list(map(float, g)), "radius": 0.5}
            for p, g in zip(pts, goals)]


def random_scene(n=60, box=30.0, seed=0):
    """``n`` disc agents at least 1.3 m apart in a ``box`` square, random goals."""
    return load_scene({"name": "rand", "timestep": 0.05, "duration": 1.0,
                       "agents": random_agents(n, box, seed)})


def set_state(world, rng, vmax):
    """Random agent velocities up to ``vmax`` [m/s], kinematics recomputed."""
    veh = world.groups[0].vehicle
    data = world.data
    ang = rng.uniform(0, 2 * np.pi, size=world.n)
    speed = rng.uniform(0, vmax, size=world.n)
    data.qvel[veh.dx] = speed * np.cos(ang)
    data.qvel[veh.dy] = speed * np.sin(ang)
    mujoco.mj_forward(world.model, data)
