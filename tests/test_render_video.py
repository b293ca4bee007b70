"""Videos of runs: frame count, size and codec, replay of a saved run gives the
same frames, rendering never changes the run, and the time it costs adds up."""

from __future__ import annotations

import re
import types

import numpy as np
import pytest

import mjcbf
from mjcbf.cli import main
from mjcbf.sim import write_run
from mjcbf.viz.render import (FrameList, FramePainter, RenderStats, VideoJob, VideoOptions,
                              expected_frames, render_run, video_summary)
from mjcbf.viz.render import video as video_module
from render_support import (SMALL, bump_scene, circle2, decoded_frames, ffprobe,  # noqa: F401
                            gl, one_line_error)

def test_short_clip_has_the_right_frames_size_and_codec(gl, tmp_path):
    scene = circle2(duration=1.0)
    video = tmp_path / "clip.mp4"
    job = VideoJob(video, SMALL)
    result = job.run(scene)
    stats = job.commit()
    T = result.trajectory["t"][-1]
    assert stats.frames == expected_frames(T, SMALL.fps) == 11
    info = ffprobe(video)
    assert "Video: h264" in info and "160x120" in info, info
    frames = decoded_frames(video)
    assert len(frames) == 11 and frames[0].shape == (120, 160, 3)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).max() > 50  # agents moved
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mp4"]  # no temp file left


def test_render_from_a_saved_run_reproduces_the_frames_of_the_run(gl, tmp_path):
    scene = bump_scene()  # moves, collides (red frames) and has a trail and arrows
    options = VideoOptions(size=(160, 120), fps=15.0, trail_seconds=1.0)
    live = FrameList()
    job = VideoJob(tmp_path / "x.mp4", options)
    result = job.run(scene, sink=live)
    job.commit()
    run_dir = write_run(result, scene, tmp_path / "run")
    replay = FrameList()
    stats = render_run(run_dir, None, options, sink=replay)
    assert stats.frames == len(live.frames) == len(replay.frames) > 10
    for k, (a, b) in enumerate(zip(live.frames, replay.frames)):
        assert np.array_equal(a, b), f"frame {k}: max abs diff {np.abs(a.astype(int) - b).max()}"


def test_cli_run_and_render_write_playable_mp4s(gl, tmp_path, capsys):
    video = tmp_path / "run.mp4"
    out = tmp_path / "run"
    code = main(["run", "circle", "--agents", "2", "--set", "duration=1.0", "--out", str(out),
                 "--video", str(video), "--size", "96x64", "--fps", "10"])
    assert code == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "video" in text and "11 frames" in text
    assert (out / "trajectory.npz").exists()
    replayed = tmp_path / "replay.mp4"
    assert main(["render", str(out), "--video", str(replayed), "--size", "96x64", "--fps", "10",
                 "--quiet"]) == 0
    a, b = decoded_frames(video), decoded_frames(replayed)
    assert len(a) == len(b) == 11 and a[0].shape == (64, 96, 3)
    assert "Video: h264" in ffprobe(replayed)


def test_rendering_does_not_change_the_run(gl):
    scene = circle2(duration=2.0)
    plain = mjcbf.run(scene).trajectory
    job = VideoJob("unused.mp4", SMALL)
    filmed = job.run(scene, sink=FrameList()).trajectory
    job.commit()
    for key in ("t", "qpos", "vel", "ctrl", "contact"):
        assert np.array_equal(plain[key], filmed[key]), key


def test_render_of_a_directory_without_trajectory(tmp_path, capsys):
    d = tmp_path / "notarun"
    d.mkdir()
    (d / "metrics.json").write_text("{}")
    code = main(["render", str(d), "--video", str(tmp_path / "v.mp4"), "--quiet"])
    one_line_error(capsys, code, "has no trajectory.npz")
    code = main(["render", str(tmp_path / "nothing"), "--video", str(tmp_path / "v.mp4")])
    one_line_error(capsys, code, "is not a directory")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notarun"]


def test_render_needs_video(tmp_path, capsys):
    code = main(["render", str(tmp_path)])
    one_line_error(capsys, code, "--video")


# ---------------------------------------------------------------------------
# What a video costs: wall = simulation + rendering.


def test_video_time_is_split_into_simulation_and_rendering(gl, monkeypatch):
    """With a clock that only moves in painting (1 s a frame) and before the
    simulation (7 s), rendering is exactly the painting and simulation the rest."""
    clock = [0.0]
    monkeypatch.setattr(video_module, "time",
                        types.SimpleNamespace(perf_counter=lambda: clock[0]))
    paints = [0]
    real_paint, real_run = FramePainter.paint, mjcbf.sim.run

    def paint(self, state, trail):
        paints[0] += 1
        clock[0] += 1.0
        return real_paint(self, state, trail)

    def run(*args, **kwargs):
        clock[0] += 7.0
        return real_run(*args, **kwargs)

    monkeypatch.setattr(FramePainter, "paint", paint)
    monkeypatch.setattr(mjcbf.sim, "run", run)
    job = VideoJob("unused.mp4", SMALL)
    job.run(circle2(duration=1.0), sink=FrameList())
    in_run = paints[0]  # painted in the step hook
    stats = job.commit()
    assert paints[0] > in_run > 5
    assert stats.render_seconds == float(paints[0])
    assert stats.sim_seconds == 7.0
    assert stats.wall_seconds == 7.0 + paints[0]
    assert stats.as_dict()["wall_time_s"] == stats.wall_seconds
    assert stats.hook_seconds == float(in_run)


def test_the_times_of_a_real_run_add_up(gl):
    job = VideoJob("unused.mp4", SMALL)
    job.run(circle2(duration=1.0), sink=FrameList())
    stats = job.commit()
    assert stats.render_seconds > 0 and stats.sim_seconds > 0
    assert stats.wall_seconds == pytest.approx(stats.sim_seconds + stats.render_seconds)
    assert 0 <= stats.encode_seconds <= stats.render_seconds


def _printed_times(line: str) -> tuple[float, float, float]:
    m = re.search(r"^  video time         wall (\d+\.\d) s = simulation (\d+\.\d) s \+ "
                  r"rendering (\d+\.\d) s \(encoding \d+\.\d s\)", line)
    assert m, line
    return tuple(float(x) for x in m.groups())  # type: ignore[return-value]


@pytest.mark.parametrize("sim,render", [(11.64, 13.96), (0.04, 0.04), (5.95, 14.74),
                                        (123.45, 0.0)])
def test_the_printed_times_add_up(sim, render):
    stats = RenderStats(frames=633, render_seconds=render, encode_seconds=render / 10,
                        sim_seconds=sim, wall_seconds=sim + render, hook_seconds=0.9 * render)
    head, line = video_summary("v.mp4", VideoOptions(), stats).split("\n")
    assert head == "  video              v.mp4: 633 frames 640x480 @ 30 fps"
    wall, s, r = _printed_times(line)
    assert wall == pytest.approx(s + r, abs=1e-9)
    assert s == pytest.approx(sim, abs=0.05) and r == pytest.approx(render, abs=0.05)
    assert line.endswith(f"; the wall time above includes {0.9 * render:.1f} s of rendering")


def test_a_replayed_video_states_its_rendering_time_only():
    stats = RenderStats(frames=11, render_seconds=2.04, encode_seconds=0.31)
    assert video_summary("v.mp4", VideoOptions(size=(96, 64), fps=10.0), stats) == \
        "  video              v.mp4: 11 frames 96x64 @ 10 fps; rendering 2.0 s (encoding 0.3 s)"


def test_cli_run_video_prints_times_that_add_up(gl, tmp_path, capsys):
    code = main(["run", "circle", "--agents", "2", "--set", "duration=1.0",
                 "--out", str(tmp_path / "run"), "--video", str(tmp_path / "v.mp4"),
                 "--size", "96x64", "--fps", "10"])
    assert code == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    line = [s for s in out.splitlines() if s.startswith("  video time ")]
    assert len(line) == 1
    wall, sim, render = _printed_times(line[0])
    assert wall == pytest.approx(sim + render, abs=1e-9)
    # The run's own wall time (the step loop) holds the rendering done per step.
    run_wall = float(re.search(r"^  wall time +(\d+\.\d+) s", out, re.M).group(1))
    in_run = float(re.search(r"includes (\d+\.\d) s of rendering$", line[0]).group(1))
    assert in_run <= render and in_run <= run_wall + 0.05
