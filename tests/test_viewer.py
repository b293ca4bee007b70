"""``mjcbf view``: what can be checked without a display.

The camera framing, goal visibility and trail geoms are checked on MuJoCo's
own ``MjvCamera`` / ``MjvOption`` / ``MjvScene`` (``mjv_updateScene`` needs no
GL context); the loop runs against a stand-in for the viewer's handle with a
simulated clock; the command line's errors are one line.
"""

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
from mjcbf.viz import viewer
from mjcbf.world import World
from render_support import one_line_error


def _wide_scene():
    """Four agents in a row along x (a wide scene), one static obstacle."""
    return mjcbf.load_scene({
        "name": "row", "timestep": 0.05, "duration": 0.5, "seed": 0,
        "agents": [{"position": [x, 0.0], "goal": [-x, 1.0], "radius": 0.4}
                   for x in (-6.0, -2.0, 2.0, 6.0)],
        "obstacles": [{"position": [0.0, 3.0], "radius": 0.5}]})


def _circle(agents: int = 2, duration: float = 0.5):
    return mjcbf.load_scene(
        {"name": "c", "timestep": 0.05, "duration": duration, "seed": 0,
         "formation": {"kind": "circle", "agents": agents, "radius": 3.0,
                       "agent_radius": 0.5}})


def _scene_of(world: World, cam: mujoco.MjvCamera, opt: mujoco.MjvOption | None = None,
              maxgeom: int = 2000) -> mujoco.MjvScene:
    scn = mujoco.MjvScene(world.model, maxgeom=maxgeom)
    mujoco.mjv_updateScene(world.model, world.data, opt or mujoco.MjvOption(), None, cam,
                           int(mujoco.mjtCatBit.mjCAT_ALL), scn)
    return scn


def _view_coordinates(scn: mujoco.MjvScene, fovy: float, aspect: float,
                      pts: np.ndarray) -> np.ndarray:
    """Points (K, 3) in MuJoCo's GL camera as (x, y) (K, 2) in [-1, 1] when in view."""
    gl = scn.camera[0]
    forward, up = np.array(gl.forward), np.array(gl.up)
    right = np.cross(forward, up)
    d = pts - np.array(gl.pos)
    depth = d @ forward
    assert np.all(depth > 0)
    t = math.tan(math.radians(fovy) / 2.0)
    return np.stack([(d @ right) / (depth * t * aspect), (d @ up) / (depth * t)], axis=-1)


# -- camera -------------------------------------------------------------------------


@pytest.mark.parametrize("size", [(313, 600), (1200, 900), (1920, 600)])
def test_the_camera_frames_every_start_goal_and_obstacle(size):
    scene = _wide_scene()
    world = World(scene)
    cam = viewer.frame_camera(mujoco.MjvCamera(), world, size)
    assert cam.type == mujoco.mjtCamera.mjCAMERA_FREE and cam.elevation == -90.0
    scn = _scene_of(world, cam)
    z = float(world.radius.max())
    pts = [(*a.position, z) for a in scene.agents] + [(*a.goal, z) for a in scene.agents] + \
        [(*o.position, z) for o in scene.obstacles]
    xy = _view_coordinates(scn, float(world.model.vis.global_.fovy), size[0] / size[1],
                           np.array(pts, dtype=float))
    assert np.all(np.abs(xy) < 1.0), xy
    assert np.max(np.abs(xy)) > 0.6  # the scene fills the view, not a speck in the middle
    assert xy[3, 0] > xy[0, 0]  # +x to the right
    assert xy[4, 1] > xy[0, 1]  # +y up (goals are at y = 1, starts at y = 0)


def test_the_camera_framing_is_the_videos():
    from mjcbf.viz.render.camera import TopCamera

    world = World(_wide_scene())
    cam = viewer.frame_camera(mujoco.MjvCamera(), world, (640, 480))
    top = TopCamera.framing(world, (640, 480))
    assert np.allclose(cam.lookat, top.center) and cam.distance == pytest.approx(top.distance)


def test_the_viewport_size_falls_back_to_four_by_three():
    assert viewer._viewport_size(types.SimpleNamespace(viewport=None)) == (1200, 900)
    rect = types.SimpleNamespace(width=313, height=600)
    assert viewer._viewport_size(types.SimpleNamespace(viewport=rect)) == (313, 600)


# -- goals --------------------------------------------------------------------------


def test_goal_markers_are_drawn_even_with_every_site_group_off():
    world = World(_circle(3))
    opt = mujoco.MjvOption()
    opt.sitegroup[:] = 0
    cam = viewer.frame_camera(mujoco.MjvCamera(), world, (640, 480))

    def goal_sites(scn):
        site = int(mujoco.mjtObj.mjOBJ_SITE)
        return sorted(mujoco.mj_id2name(world.model, mujoco.mjtObj.mjOBJ_SITE, g.objid)
                      for g in scn.geoms[:scn.ngeom] if g.objtype == site)

    assert goal_sites(_scene_of(world, cam, opt)) == []
    viewer.show_goals(opt, world.model)
    assert goal_sites(_scene_of(world, cam, opt)) == ["goal0", "goal1", "goal2"]


# -- trails -------------------------------------------------------------------------


def test_trails_keep_one_point_per_interval_within_their_length():
    trails = viewer.Trails(seconds=1.0, rate=10.0)
    for k in range(40):  # 0.025 s apart: every fourth is the first of its 0.1 s
        t = 0.025 * k
        if trails.due(t):
            trails.add(t, np.full((2, 2), t))
    pts = trails.points(0.975, np.full((2, 2), 9.0))
    kept = pts[:-1, 0, 0]
    assert np.allclose(np.diff(kept), 0.1) and kept[0] >= 0.975 - 1.0 - 1e-9
    assert np.all(pts[-1] == 9.0)
    trails.clear()
    assert trails.points(2.0, np.zeros((2, 2))).shape == (1, 2, 2)


def test_trail_segments_are_lines_fading_from_the_floor_to_the_agent():
    world = World(_circle(2))
    scn = mujoco.MjvScene(world.model, maxgeom=100)
    rgba = np.array([[0.0, 0.0, 1.0, 1.0], [0.0, 1.0, 0.0, 1.0]], dtype=np.float32)
    trail = np.zeros((4, 2, 2))
    trail[:, 0, 0] = [0.0, 1.0, 2.0, 3.0]  # agent 0 moves along x; agent 1 stands still
    scn.ngeom = 5  # geoms already in the scene stay
    assert viewer.draw_trails(scn, trail, rgba, width=3.0) == 3
    assert scn.ngeom == 8
    segs = scn.geoms[5:8]
    assert all(g.type == mujoco.mjtGeom.mjGEOM_LINE for g in segs)
    assert all(g.category == mujoco.mjtCatBit.mjCAT_DECOR for g in segs)
    # A line geom starts at pos and runs size[2] along the z axis of its frame.
    assert [round(float(g.pos[0]), 6) for g in segs] == [0.0, 1.0, 2.0]
    ends = [np.array(g.pos) + g.size[2] * np.array(g.mat).reshape(3, 3)[:, 2] for g in segs]
    assert np.allclose([e[0] for e in ends], [1.0, 2.0, 3.0])
    assert all(g.pos[2] == pytest.approx(0.02) for g in segs)
    assert np.allclose(segs[-1].rgba, rgba[0])  # newest: the agent's colour
    floor = viewer.TRAIL_FLOOR[:3]
    gaps = [np.linalg.norm(np.array(g.rgba[:3]) - floor) for g in segs]
    assert gaps[0] < gaps[1] < gaps[2]  # older segments are nearer the floor's colour
    assert all(g.rgba[3] == 1.0 for g in segs)  # opaque: faded by colour, not alpha


def test_trails_never_overflow_the_scene():
    world = World(_circle(2))
    scn = mujoco.MjvScene(world.model, maxgeom=4)
    trail = np.cumsum(np.ones((10, 2, 2)), axis=0)
    assert viewer.draw_trails(scn, trail, np.ones((2, 4), dtype=np.float32)) == 4
    assert scn.ngeom == 4
    assert viewer.draw_trails(scn, trail, np.ones((2, 4), dtype=np.float32)) == 0
    assert viewer.draw_trails(scn, trail[:1], np.ones((2, 4), dtype=np.float32)) == 0


# -- the loop -----------------------------------------------------------------------


class FakeClock:
    """Wall time that moves only when the loop sleeps, or by ``tick`` per reading."""

    def __init__(self, tick: float = 0.0):
        self.t, self.tick = 0.0, tick

    def __call__(self) -> float:
        self.t += self.tick
        return self.t

    def sleep(self, dt: float) -> None:
        self.t += dt


class FakeHandle:
    """What ``run_viewer`` uses of ``mujoco.viewer.Handle``; open for ``frames`` syncs."""

    def __init__(self, model, frames: int, on_sync=None):
        self.cam, self.opt = mujoco.MjvCamera(), mujoco.MjvOption()
        self.opt.sitegroup[:] = 0
        self.user_scn = mujoco.MjvScene(model, maxgeom=1000)
        self.viewport = types.SimpleNamespace(width=800, height=600)
        self.frames, self.synced, self.closed = frames, 0, False
        self.on_sync = on_sync
        self.trail_geoms: list[int] = []

    def lock(self):
        return contextlib.nullcontext()

    def is_running(self) -> bool:
        return not self.closed and self.synced < self.frames

    def sync(self) -> None:
        self.synced += 1
        self.trail_geoms.append(self.user_scn.ngeom)
        if self.on_sync is not None:
            self.on_sync(self)

    def close(self) -> None:
        self.closed = True


def test_the_loop_keeps_real_time_frames_the_scene_and_draws_trails():
    scene = _circle(2, duration=10.0)
    world = World(scene)
    handle = FakeHandle(world.model, frames=61)
    clock = FakeClock()
    steps = viewer.run_viewer(handle, world, make_controller(scene.method, world),
                              steps=scene.steps, clock=clock, sleep=clock.sleep)
    # Frame k starts at k / 60 s of wall time and steps up to that simulation time.
    assert world.data.time == pytest.approx(1.0, abs=scene.timestep)
    assert steps == round(world.data.time / scene.timestep)
    assert handle.cam.type == mujoco.mjtCamera.mjCAMERA_FREE and handle.cam.elevation == -90
    assert handle.opt.sitegroup[0] == 1
    assert handle.trail_geoms[0] == 0 and handle.trail_geoms[-1] > 0


def test_the_loop_stops_stepping_at_the_end_of_the_episode():
    scene = _circle(2, duration=0.5)
    world = World(scene)
    handle = FakeHandle(world.model, frames=120)
    clock = FakeClock()
    steps = viewer.run_viewer(handle, world, make_controller(scene.method, world),
                              steps=scene.steps, clock=clock, sleep=clock.sleep)
    assert steps == scene.steps == 10
    assert world.data.time == pytest.approx(0.5)
    assert handle.synced == 120  # the window stayed open on the last state


def test_a_slow_controller_gives_slow_motion_not_a_backlog():
    scene = _circle(2, duration=10.0)
    world = World(scene)
    handle = FakeHandle(world.model, frames=20)
    clock = FakeClock(tick=0.02)  # every reading of the clock is 20 ms later
    steps = viewer.run_viewer(handle, world, make_controller(scene.method, world),
                              steps=scene.steps, clock=clock, sleep=clock.sleep)
    assert 0 < steps <= 20  # at most one step per frame


def test_a_reset_from_the_viewer_restarts_the_scene():
    scene = _circle(2, duration=10.0)
    world = World(scene)
    start = world.read()[1].copy()

    def reset_once(h):
        if h.synced == 30:
            mujoco.mj_resetData(world.model, world.data)

    handle = FakeHandle(world.model, frames=31, on_sync=reset_once)
    clock = FakeClock()
    viewer.run_viewer(handle, world, make_controller(scene.method, world), steps=scene.steps,
                      clock=clock, sleep=clock.sleep)
    assert world.data.time == 0.0 and np.allclose(world.read()[1], start)
    assert handle.trail_geoms[-1] == 0


def test_the_space_bar_pauses_and_resumes_without_a_jump():
    scene = _circle(2, duration=10.0)
    world = World(scene)
    pause = viewer.PauseKey()
    times = []

    def keys(h):
        times.append(world.data.time)
        if h.synced in (20, 50):  # pause after frame 20, resume after frame 50
            pause(viewer.PauseKey.SPACE)
        pause(65)  # other keys do nothing

    handle = FakeHandle(world.model, frames=70, on_sync=keys)
    clock = FakeClock()
    viewer.run_viewer(handle, world, make_controller(scene.method, world), steps=scene.steps,
                      pause=pause, clock=clock, sleep=clock.sleep)
    assert times[20] == times[49]  # paused: nothing stepped
    # Resumed where it stopped: 20 more frames of 1/60 s after the pause.
    assert times[69] == pytest.approx(times[49] + 20 / 60, abs=scene.timestep)


# -- the command line ---------------------------------------------------------------


def test_view_without_a_display_is_one_line(capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    code = main(["view", "circle", "--agents", "2"])
    one_line_error(capsys, code, "view: no display (DISPLAY is not set)")


def test_view_on_a_display_that_cannot_be_opened_is_one_line(capsys, monkeypatch):
    pytest.importorskip("glfw")
    monkeypatch.setenv("DISPLAY", ":9731")  # no X server there
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    code = main(["view", "circle", "--agents", "2"])
    one_line_error(capsys, code, "view: cannot open a window on display ':9731'")


def test_ctrl_c_closes_the_viewer_and_exits_130(capsys, monkeypatch):
    import mujoco.viewer

    handles = []

    def interrupt(h):
        if h.synced == 3:
            raise KeyboardInterrupt

    def launch_passive(model, data, **kwargs):
        handles.append(FakeHandle(model, frames=100, on_sync=interrupt))
        return handles[0]

    monkeypatch.setattr(viewer, "check_display", lambda: None)
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    code = main(["view", "circle", "--agents", "2"])
    assert code == 130
    assert capsys.readouterr().err == "mjcbf: interrupted\n"
    assert handles[0].closed and handles[0].synced == 3


def test_closing_the_window_ends_view_with_0(monkeypatch):
    import mujoco.viewer

    handles = []

    def launch_passive(model, data, **kwargs):
        handles.append(FakeHandle(model, frames=2))
        return handles[0]

    monkeypatch.setattr(viewer, "check_display", lambda: None)
    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    assert main(["view", "circle", "--agents", "2"]) == 0
    assert handles[0].closed
