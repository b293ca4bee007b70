"""Painting frames: agent colours where their positions project, red on MuJoCo
contact for exactly those frames, off-screen buffer sizes."""

from __future__ import annotations

import colorsys

import numpy as np
import pytest

from mjcbf.errors import RenderError
from mjcbf.viz.render import (CONTACT_RGBA, FrameList, FramePainter, FrameState, VideoJob,
                              VideoOptions, world_for_video)
from mjcbf.world import agent_color
from render_support import bump_scene, circle2, gl, hue, patch  # noqa: F401 (gl: fixture)


def test_agent_colour_where_its_position_projects_and_red_in_contact(gl):
    scene = circle2()
    options = VideoOptions(size=(320, 240), trail_seconds=0, arrow_seconds=0, show_time=False)
    world = world_for_video(scene, options)
    _, P, V = world.read()
    with FramePainter(world, options) as painter:
        plain = painter.paint(FrameState(0.0, world.data.qpos.copy(), P, V,
                                         np.zeros(2, dtype=bool)), P[None])
        hit = painter.paint(FrameState(0.0, world.data.qpos.copy(), P, V,
                                       np.array([True, False])), P[None])
        cam = painter.camera
    r = world.radius
    for i in range(2):
        # Half-way to the rim along +x, away from the specular highlight at the centre.
        px = cam.project(P[i] + np.array([0.5 * r[i], 0.0]))
        rgb = patch(plain, px)
        want = agent_color(i, 2)
        assert abs(hue(rgb) - hue(want)) < 0.04, (i, rgb, want)
        assert colorsys.rgb_to_hsv(*rgb)[1] > 0.4  # saturated: an agent, not the floor
    red = patch(hit, cam.project(P[0] + np.array([0.5 * r[0], 0.0])))
    assert red[0] > 0.7 and red[1] < 0.25 and red[2] < 0.25, red
    other = patch(hit, cam.project(P[1] + np.array([0.5 * r[1], 0.0])))
    assert np.allclose(other, patch(plain, cam.project(P[1] + np.array([0.5 * r[1], 0.0]))))
    # The floor half-way between them is neither agent colour nor red.
    floor = patch(plain, cam.project(0.5 * (P[0] + P[1]) + np.array([0.0, 1.0])))
    assert colorsys.rgb_to_hsv(*floor)[1] < 0.1


def test_agents_in_mujoco_contact_are_red_for_exactly_those_frames(gl):
    scene = bump_scene()
    # One frame per physics step (fps = 1 / timestep), so every contact step is shown.
    options = VideoOptions(size=(240, 160), fps=20.0, trail_seconds=0, arrow_seconds=0,
                           show_time=False)
    sink = FrameList()
    job = VideoJob("unused.mp4", options)
    result = job.run(scene, sink=sink)
    job.commit()
    contact = result.trajectory["contact"]
    assert contact[:, 0].any() and not contact[:, 0].all()  # the scene does collide
    cam = job.video.painter.camera
    pos = result.trajectory["pos"]
    assert len(sink.frames) == len(pos)
    for k, frame in enumerate(sink.frames):
        for i in (0, 1):
            # Outer side of each disc: never covered by the other agent.
            side = -1.0 if i == 0 else 1.0
            rgb = patch(frame, cam.project(pos[k, i] + np.array([side * 0.25, 0.0])))
            is_red = rgb[0] > 0.6 and rgb[1] < 0.25 and rgb[2] < 0.25
            assert is_red == bool(contact[k, i]), (k, i, rgb, contact[k, i])


def test_large_frames_get_a_large_enough_offscreen_buffer(gl):
    scene = circle2()
    options = VideoOptions(size=(2048, 1200), show_time=False)
    world = world_for_video(scene, options)
    assert world.model.vis.global_.offwidth >= 2048 and world.model.vis.global_.offheight >= 1200
    _, P, V = world.read()
    with FramePainter(world, options) as painter:
        frame = painter.paint(FrameState(0.0, world.data.qpos.copy(), P, V,
                                         np.zeros(2, dtype=bool)), P[None])
    assert frame.shape == (1200, 2048, 3)


def test_a_world_with_a_small_buffer_is_a_clear_error(gl):
    from mjcbf.world import World

    world = World(circle2(), offscreen=(320, 240))
    with pytest.raises(RenderError, match="exceeds the off-screen buffer 320x240"):
        FramePainter(world, VideoOptions(size=(640, 480)))


def test_contact_colour_is_no_agent_colour():
    for n in (2, 12, 50):
        for i in range(n):
            h = hue(agent_color(i, n))
            assert min(h, 1 - h) > 0.05 and hue(CONTACT_RGBA) < 0.01
