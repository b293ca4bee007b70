"""The sampling baselines (VO, RVO, OVVO) in 3-D: samples in the reach ball and
the speed limit, the controller's choice against a brute-force evaluation of
each penalty, head-on spheres avoiding each other, refusals, and the planar
code unchanged (values computed from the planar code before 3-D existed)."""

import hashlib
import math
import zlib
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from mjcbf.controllers import make_controller
from mjcbf.controllers.sampling import SamplingController
from mjcbf.controllers.sampling_draw import planar_density_samples, sample_velocities
from mjcbf.errors import MjcbfError
from mjcbf.scenefile import load_scene, scene_source
from mjcbf.sim import run
from mjcbf.spec import AgentSpec
from mjcbf.world import World


def _sphere(n, method, *overrides, seed=0):
    src, ov = scene_source("sphere", n, list(overrides))
    return load_scene(src, overrides=ov, method=method, seed=seed)


def test_samples_lie_in_the_reach_ball_and_the_speed_limit():
    rng = np.random.default_rng(1)
    # Resting, cruising, at the speed limit (the clipping path), and one whose
    # reach ball pokes through the speed ball.
    v = np.array([[0.0, 0.0, 0.0], [0.3, -0.2, 0.5], [0.0, 2.0, 0.0], [1.2, 1.2, 1.0]])
    reach = np.array([0.05, 0.05, 0.1, 0.2])
    v_max = np.full(4, 2.0)
    cand = sample_velocities(rng, v, reach, v_max, 4000)
    assert cand.shape == (4, 4000, 3)
    dist = np.linalg.norm(cand - v[:, None, :], axis=-1)
    assert np.all(dist <= reach[:, None] * (1 + 1e-12))
    assert np.all(np.linalg.norm(cand, axis=-1) <= v_max[:, None] * (1 + 1e-12))
    # Uniform in the ball: an eighth of the volume within half the radius, and
    # no preferred direction, along the third axis too.
    inner = np.mean(dist[:2] <= 0.5 * reach[:2, None], axis=1)
    assert np.all((inner > 0.10) & (inner < 0.15))
    off = (cand[:2] - v[:2, None, :]) / reach[:2, None, None]
    assert np.all(np.abs(off.mean(axis=1)) < 0.03)
    assert np.all(np.abs(np.mean(off ** 2, axis=1) - 0.2) < 0.02)   # E[x^2] = 1/5
    # Deterministic given the generator.
    again = sample_velocities(np.random.default_rng(1), v, reach, v_max, 4000)
    assert np.array_equal(cand, again)


def test_planar_density_sample_count():
    assert planar_density_samples(250) == 2974
    n3 = planar_density_samples(1000)
    assert (4 * math.pi / 3 / n3) ** (1 / 3) == pytest.approx(math.sqrt(math.pi / 1000), rel=1e-3)


# ---------------------------------------------------------------------------
# Brute force: the penalties of the module docstring, one sample and one
# object at a time, in plain Python.


def _tcol(p, v, r, t_overlap):
    if p @ p <= r * r:
        return t_overlap
    a, b, c = v @ v, 2.0 * (p @ v), p @ p - r * r
    disc = b * b - 4 * a * c
    if a <= 1e-12 or disc < 0 or b >= 0:
        return math.inf
    t = (-b - math.sqrt(disc)) / (2 * a)
    return t if t > 0 else math.inf


def _brute(c, i, vp, P, V, v_des):
    """Penalty of sample ``vp`` (3,) of agent ``i`` (scene index)."""
    cfg = c.config
    terms = []
    for j in range(len(P)):
        if j == i:
            continue
        p, r = P[j] - P[i], c.R[i] + c.R[j]
        if c.penalty == "ovvo":
            w = vp - V[j]
            if w @ w <= 1e-12 or p @ w <= 0:
                continue
            t_p = (p @ w) / (w @ w)
            d_v = np.linalg.norm(p - t_p * w) - r
            terms.append(max(d_v, cfg.min_clearance) ** -cfg.c1
                         * max(t_p, cfg.min_pass_time) ** -cfg.c2)
        else:
            rel = V[j] - vp if c.penalty == "vo" else V[j] + V[i] - 2 * vp
            terms.append(1.0 / _tcol(p, rel, r, float(c.t_overlap.min())))
    goal = np.linalg.norm(vp - v_des)
    if c.penalty == "ovvo":
        return cfg.k_tp * sum(terms) + cfg.k_vd * goal
    return max(terms, default=0.0) + goal


@pytest.mark.parametrize("method", ["vo", "rvo", "ovvo"])
def test_choice_is_the_least_brute_force_penalty_of_the_samples(method):
    # Five spheres on a 1.6 m sphere flying at its centre: every pair is close
    # and most samples predict collisions.
    world = World(_sphere(5, method, "formation.radius=1.6", "formation.agent_radius=0.3"))
    veh = world.groups[0].vehicle
    X = veh.read_state(world.data)
    centre = X[:, 0:3].mean(axis=0)
    heading = centre - X[:, 0:3]
    world.data.qvel[veh.dq] = 0.8 * heading / np.linalg.norm(heading, axis=1)[:, None]
    c = make_controller(method, world)
    seen = []
    c.reference_filters[0] = lambda X, goals, dt, U: seen.append(U.copy()) or U
    U = c.compute(world.data)[0]
    _, P, V = world.read(world.data)
    dt = world.scene.timestep
    v_des = V + dt * seen[0]
    cand = sample_velocities(c.step_rng(0), V, c.u_max * dt, c.v_max, c.config.samples)
    assert cand.shape == (5, 250, 3)
    urgent = 0
    for i in range(5):
        J = np.array([_brute(c, i, vp, P, V, v_des[i]) for vp in cand[i]])
        k = int(np.argmin(J))
        np.testing.assert_allclose(U[i], (cand[i, k] - V[i]) / dt, rtol=0, atol=1e-9)
        goal = np.linalg.norm(cand[i] - v_des[i], axis=1)
        urgent += k != int(np.argmin(goal))
    assert urgent >= 3     # the collision terms, not |v' - v_des| alone, chose


def test_agents_scored_in_chunks_choose_as_in_one_block(monkeypatch):
    from mjcbf.controllers import sampling as S

    def commands():
        world = World(_sphere(6, "rvo", "formation.radius=1.6", "formation.agent_radius=0.3"))
        c = make_controller("rvo", world)
        for _ in range(5):
            c(world.model, world.data)
            mujoco.mj_step(world.model, world.data)
        return c.compute(world.data)[0]

    whole = commands()
    monkeypatch.setattr(S, "CHUNK", 1)          # one agent per chunk
    assert np.array_equal(commands(), whole)


@pytest.mark.parametrize("method", ["vo", "rvo"])
def test_head_on_spheres_avoid_each_other(method):
    pairs = [((0, 0, 3), (6, 4, 8)), ((6, 4, 8), (0, 0, 3))]
    agents = tuple(AgentSpec(position=tuple(map(float, p)), goal=tuple(map(float, g)),
                             radius=0.5, velocity=(0.0, 0.0, 0.0),
                             dynamics="double_integrator_3d") for p, g in pairs)
    scene = replace(_sphere(2, method), name="pair3d", agents=agents, duration=30.0)
    res = run(scene)
    m = res.metrics
    assert m["collisions"] == 0 and m["success"]
    assert m["min_clearance"] > 0.0
    # They left the line between start and goal by more than a radius to pass
    # (straight on, the centres would meet).
    pos = np.asarray(res.trajectory["pos"])            # (T, 2, 3)
    a, b = np.array(pairs[0][0], float), np.array(pairs[0][1], float)
    axis = (b - a) / np.linalg.norm(b - a)
    off = (pos - a) - np.einsum("tnj,j->tn", pos - a, axis)[..., None] * axis
    assert np.linalg.norm(off, axis=-1).max() > 0.5


def test_controller_handles_2d_and_3d_and_refuses_what_it_cannot_do():
    assert SamplingController.dims == (2, 3)
    with pytest.raises(MjcbfError, match="3-D") as e:
        make_controller("orca", World(_sphere(2, "orca")))
    assert "\n" not in str(e.value)
    src, ov = scene_source("quad", 4, [])
    with pytest.raises(MjcbfError, match="zoh_exact") as e:
        make_controller("vo", World(load_scene(src, overrides=ov, method="vo")))
    assert "\n" not in str(e.value)


# ---------------------------------------------------------------------------
# The planar code is unchanged: values computed before the 3-D code existed.

PLANAR_SAMPLES_SHA = "073abf67297081a7cad0fbe03bc5005abc8a7d3ce907426dff8c694189e479a4"
PLANAR_U_AFTER_150_STEPS = {      # circle4, seed 3, agents' commands at t = 7.5 s
    "vo": "c84909f7c6695634dbe523179ee016b6fcaf1d0d09f819bc27564d64406e52f4",
    "rvo": "2f3df2c9e38f2036645f4bc1d093ef6913fe5b0df113e8e837e7ad5fce433ee8",
    "ovvo": "ba7814008cea53afd341dda57410a84c69d34142774c581fedc306d44135b4c6",
}


def test_planar_sample_set_is_unchanged():
    rng = np.random.default_rng([7, 3, zlib.crc32(b"vo")])
    v = np.array([[0.3, -0.2], [1.0, 0.0], [0.0, 0.0]])   # agent 1 at its limit: clipping
    cand = sample_velocities(rng, v, np.array([0.1, 0.1, 0.05]), np.ones(3), 250)
    assert cand.shape == (3, 250, 2)
    assert cand[0, 0, 0] == 0.25600331570337587 and cand[2, 0, 1] == 0.007763997959667881
    assert hashlib.sha256(cand.tobytes()).hexdigest() == PLANAR_SAMPLES_SHA


@pytest.mark.parametrize("method", ["vo", "rvo", "ovvo"])
def test_planar_choice_is_unchanged(method):
    src, ov = scene_source("circle", 4, [])
    world = World(load_scene(src, overrides=ov, method=method, seed=3))
    c = make_controller(method, world)
    for _ in range(150):     # to t = 7.5 s, where the four agents meet
        c(world.model, world.data)
        mujoco.mj_step(world.model, world.data)
    U = np.ascontiguousarray(c.compute(world.data)[0])
    if method == "vo":
        assert U[0, 0] == 0.0024053862022256622 and U[3, 1] == 0.052211526236572714
    assert hashlib.sha256(U.tobytes()).hexdigest() == PLANAR_U_AFTER_150_STEPS[method]
