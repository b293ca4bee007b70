"""3-D runs in ``mjcbf plot`` (3-D axes, obstacles of every shape, red
contacts, planar and 3-D panels side by side) and in the viewer's headless
pieces (oblique framing, trails through the agents' centres, the loop)."""

from __future__ import annotations

import contextlib
import math
import types

import mujoco
import numpy as np
import pytest

import mjcbf
from mjcbf.cli import main
from mjcbf.controllers import make_controller
from mjcbf.errors import MjcbfError
from mjcbf.sim import write_run
from mjcbf.viz import viewer
from mjcbf.viz.plot import RunData, draw_run, load_run, plot_runs
from mjcbf.viz.plot3d import _box_faces, extent_3d
from mjcbf.world import World, agent_color

OBSTACLES = [{"position": [0.0, 0.0, 2.0], "radius": 0.5},
             {"shape": "box", "position": [0.0, 2.5, 2.0], "size": [0.3, 0.3, 1.0],
              "quat": [0.9238795, 0.0, 0.0, 0.3826834]},
             {"shape": "capsule", "position": [0.0, -2.5, 2.0], "radius": 0.3, "length": 1.5,
              "axis": [0.0, 1.0, 1.0]}]


def _sphere_scene(duration=3.0, obstacles=True):
    doc = {"name": "s3", "dynamics": "double_integrator_3d", "timestep": 0.05,
           "duration": duration, "seed": 0,
           "agents": [{"position": [-4.0, 0.0, 2.0], "goal": [4.0, 0.5, 3.0], "radius": 0.4},
                      {"position": [4.0, 0.0, 2.5], "goal": [-4.0, -0.5, 1.5], "radius": 0.4},
                      {"position": [0.0, 4.0, 4.0], "goal": [0.0, -4.0, 4.0], "radius": 0.4}]}
    if obstacles:
        doc["obstacles"] = OBSTACLES
    return mjcbf.load_scene(doc)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("runs3d")
    s3 = _sphere_scene()
    s2 = mjcbf.load_scene({"name": "c2", "timestep": 0.05, "duration": 2.0,
                           "formation": {"kind": "circle", "agents": 2, "radius": 3.0}})
    return (write_run(mjcbf.run(s3), s3, base / "s3"), write_run(mjcbf.run(s2), s2, base / "c2"))


def _image(path):
    import matplotlib.image

    return matplotlib.image.imread(str(path))[..., :3]


def _has_colour(img, rgb, tol=0.08):
    return bool(np.any(np.all(np.abs(img - np.asarray(rgb)[None, None, :3]) < tol, axis=2)))


def test_a_3d_run_loads_and_plots_on_3d_axes(runs, tmp_path):
    run = load_run(runs[0])
    assert run.dim == 3 and run.pos.shape[2] == 3 and len(run.obstacles) == 3
    out = plot_runs([runs[0]], tmp_path / "s3.png", dpi=80)
    img = _image(out)
    for i in range(3):
        assert _has_colour(img, agent_color(i, 3)[:3]), i
    assert not _has_colour(img, (0.95, 0.05, 0.05), tol=0.05)  # no contacts, no red


def test_planar_and_3d_panels_share_a_figure_and_the_cli(runs, tmp_path):
    from matplotlib.figure import Figure
    from mpl_toolkits.mplot3d import Axes3D

    assert main(["plot", str(runs[1]), str(runs[0]), "--out", str(tmp_path / "mix.png"),
                 "--dpi", "50"]) == 0
    h, w = _image(tmp_path / "mix.png").shape[:2]
    assert (h, w) == (160, 320)                      # two 3.2-inch panels at 50 dpi
    # draw_run dispatches on the run's dimension.
    fig = Figure()
    ax2 = fig.add_subplot(1, 2, 1)
    ax3 = fig.add_subplot(1, 2, 2, projection="3d")
    draw_run(ax2, load_run(runs[1]))
    draw_run(ax3, load_run(runs[0]))
    assert isinstance(ax3, Axes3D) and not isinstance(ax2, Axes3D)
    assert ax3.get_zlim()[1] > 4.0                   # the z extent covers the agents


def test_contacts_of_a_3d_run_are_red(runs, tmp_path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    run = load_run(runs[0])
    hit = np.zeros_like(run.contact)
    hit[len(hit) // 3: len(hit) // 2, 0] = True
    for contact, red in ((run.contact, False), (hit, True)):
        fig = Figure(figsize=(3, 3))
        FigureCanvasAgg(fig)
        draw_run(fig.add_subplot(projection="3d"),
                 RunData(**{**vars(run), "contact": contact}), title="t")
        fig.savefig(tmp_path / "c.png", dpi=80)
        assert _has_colour(_image(tmp_path / "c.png"), (0.95, 0.05, 0.05), 0.05) == red


def test_extent_and_box_faces():
    run = types.SimpleNamespace(pos=np.array([[[0.0, 0.0, 1.0]], [[1.0, 2.0, 3.0]]]),
                                goal=np.array([[4.0, 0.0, 0.0]]), radius=np.array([0.5]),
                                obstacles=())
    lo, hi = extent_3d(run)
    assert np.allclose(lo, [-0.5, -0.5, -0.5]) and np.allclose(hi, [4.5, 2.5, 3.5])
    faces = _box_faces(np.zeros(3), np.array([1.0, 2.0, 3.0]), np.eye(3))
    assert len(faces) == 6
    for f in faces:
        # Consecutive corners share an edge: they differ along one axis only.
        steps = np.diff(np.vstack([f, f[:1]]), axis=0)
        assert all(np.count_nonzero(np.abs(s) > 1e-12) == 1 for s in steps)


def test_a_malformed_trajectory_is_one_line(tmp_path):
    d = tmp_path / "bad"
    d.mkdir()
    np.savez(d / "trajectory.npz", t=np.zeros(2), pos=np.zeros((2, 3, 4)),
             radius=np.ones(3), goal=np.zeros((3, 4)))
    with pytest.raises(MjcbfError, match=r"pos must be \(T, N, 2\) or \(T, N, 3\)"):
        load_run(d)
    np.savez(d / "trajectory.npz", t=np.zeros(2), pos=np.zeros((2, 3, 3)),
             radius=np.ones(3), goal=np.zeros((3, 2)))
    with pytest.raises(MjcbfError, match=r"goal must have shape \(3, 3\)"):
        load_run(d)


# -- the viewer's headless pieces ------------------------------------------------------


def test_the_viewer_frames_a_3d_scene_as_its_videos():
    from mjcbf.viz.render.camera import SwarmCamera

    world = World(_sphere_scene())
    cam = viewer.frame_camera(mujoco.MjvCamera(), world, (640, 480))
    swarm = SwarmCamera.framing(world, (640, 480))
    assert np.allclose(cam.lookat, swarm.center) and cam.distance == pytest.approx(swarm.distance)
    assert cam.elevation == swarm.elevation and cam.azimuth == swarm.azimuth
    scn = mujoco.MjvScene(world.model, maxgeom=500)
    mujoco.mjv_updateScene(world.model, world.data, mujoco.MjvOption(), None, cam,
                           int(mujoco.mjtCatBit.mjCAT_ALL), scn)
    gl = scn.camera[0]
    forward, up = np.array(gl.forward), np.array(gl.up)
    right = np.cross(forward, up)
    pts = np.array([a.position for a in world.scene.agents]
                   + [a.goal for a in world.scene.agents], dtype=float)
    d = pts - np.array(gl.pos)
    depth = d @ forward
    t = math.tan(math.radians(float(world.model.vis.global_.fovy)) / 2.0)
    xy = np.stack([(d @ right) / (depth * t * 640 / 480), (d @ up) / (depth * t)], axis=1)
    assert np.all(depth > 0) and np.all(np.abs(xy) < 1.0)


def test_3d_trails_run_through_the_agents_centres():
    world = World(_sphere_scene(obstacles=False))
    scn = mujoco.MjvScene(world.model, maxgeom=100)
    trail = np.zeros((3, 3, 3))
    trail[:, 0] = [[0.0, 0.0, 1.0], [1.0, 0.0, 2.0], [2.0, 0.0, 4.0]]   # agent 0 climbs
    trail[:, 1:] = 5.0                                                   # the others stand
    assert viewer.draw_trails(scn, trail, np.ones((3, 4), dtype=np.float32)) == 2
    segs = scn.geoms[:2]
    starts = np.array([g.pos for g in segs])
    ends = np.array([np.array(g.pos) + g.size[2] * np.array(g.mat).reshape(3, 3)[:, 2]
                     for g in segs])
    assert np.allclose(starts, trail[:2, 0]) and np.allclose(ends, trail[1:, 0], atol=1e-6)


class _Handle:
    """What ``run_viewer`` uses of ``mujoco.viewer.Handle``; open for ``frames`` syncs."""

    def __init__(self, model, frames):
        self.cam, self.opt = mujoco.MjvCamera(), mujoco.MjvOption()
        self.user_scn = mujoco.MjvScene(model, maxgeom=1000)
        self.viewport = types.SimpleNamespace(width=800, height=600)
        self.frames, self.synced, self.geoms = frames, 0, []

    def lock(self):
        return contextlib.nullcontext()

    def is_running(self):
        return self.synced < self.frames

    def sync(self):
        self.synced += 1
        self.geoms.append(self.user_scn.ngeom)


def test_the_viewer_loop_steps_a_3d_scene():
    scene = _sphere_scene(duration=1.0)
    world = World(scene)
    handle = _Handle(world.model, frames=90)
    clock = types.SimpleNamespace(t=0.0)

    def now():
        return clock.t

    def sleep(dt):
        clock.t += max(dt, 1.0 / 60.0)

    steps = viewer.run_viewer(handle, world, make_controller(scene.method, world),
                              steps=scene.steps, clock=now, sleep=sleep)
    assert steps == scene.steps                  # 90 frames at 1/60 s cover the 1 s
    assert max(handle.geoms) > 0                 # trails were drawn
    assert np.linalg.norm(world.read()[1] - np.array([a.position for a in scene.agents]),
                          axis=1).min() > 0.05   # the agents moved in space
