"""What a video needs: the OpenGL backend (one-line errors naming what to
install) and ffmpeg (mp4s that mediapy, as installed, reads back)."""

from __future__ import annotations

import types

import numpy as np
import pytest

import mjcbf
from mjcbf.cli import main
from mjcbf.errors import RenderError
from mjcbf.viz.render import Mp4Sink, VideoOptions, ffmpeg_path
from mjcbf.viz.render import backend
from render_support import decoded_frames, ffprobe, one_line_error


def test_unknown_backend(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "vulkan9")
    code = main(["run", "circle", "--agents", "2", "--out", str(tmp_path / "o"),
                 "--video", str(tmp_path / "v.mp4"), "--quiet"])
    err = one_line_error(capsys, code, "MUJOCO_GL: unknown backend 'vulkan9'")
    assert "libegl1" in err and "libosmesa6" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("value,expected", [("nope", "unknown backend 'nope'"),
                                            ("disable", "turns rendering off")])
def test_unusable_backend_message_names_what_to_install(value, expected, monkeypatch):
    from mjcbf.viz.render import check_backend

    monkeypatch.setenv("MUJOCO_GL", value)
    with pytest.raises(RenderError) as exc:
        check_backend()
    assert expected in str(exc.value)
    assert "libegl1" in str(exc.value) and "libosmesa6" in str(exc.value)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("failed,expected", [
    (("osmesa", "AttributeError: 'NoneType' object has no attribute 'glGetError'"),
     "MUJOCO_GL=osmesa: the OpenGL backend cannot be loaded (AttributeError"),
    (("foo", "RuntimeError: invalid value for environment variable MUJOCO_GL: foo"),
     "MUJOCO_GL: unknown backend 'foo'")])
def test_a_backend_that_failed_at_import_is_one_line(failed, expected, monkeypatch):
    """When ``import mujoco`` failed on MUJOCO_GL, mjcbf records it in
    ``mjcbf.headless.GL_ERROR`` (and imports mujoco with rendering off)."""
    from mjcbf import headless
    from mjcbf.viz.render import check_backend

    monkeypatch.setattr(headless, "GL_ERROR", failed)
    monkeypatch.setenv("MUJOCO_GL", "disable")
    with pytest.raises(RenderError) as exc:
        check_backend()
    msg = str(exc.value)
    assert expected in msg and "libegl1" in msg and "libosmesa6" in msg and "\n" not in msg


def test_a_gl_context_that_cannot_start_is_one_line_naming_what_to_install(monkeypatch):
    import mujoco

    from mjcbf.viz.render import open_renderer

    def no_context(*args, **kwargs):
        raise mujoco.FatalError("gladLoadGL error\nsecond line")

    monkeypatch.setattr(mujoco, "Renderer", no_context)
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    with pytest.raises(RenderError) as exc:
        open_renderer(model, 32, 32)
    msg = str(exc.value)
    assert "\n" not in msg and "cannot create an OpenGL context" in msg
    assert "libegl1" in msg and "libosmesa6" in msg and "gladLoadGL error" in msg


# ---------------------------------------------------------------------------
# ffmpeg: what the project writes, the ecosystem reads.


def _test_frames(n: int = 12, h: int = 64, w: int = 96) -> list[np.ndarray]:
    """Smooth gradients with a moving bright square (survive H.264 well)."""
    y, x = np.mgrid[0:h, 0:w]
    frames = []
    for k in range(n):
        f = np.stack([x * 255 // w, y * 255 // h, np.full_like(x, 128)], axis=-1)
        f[8:24, 4 + 5 * k:20 + 5 * k] = 250
        frames.append(f.astype(np.uint8))
    return frames


def test_mediapy_reads_back_a_video_of_the_project_writer(tmp_path):
    """``mediapy.read_video`` as installed reads what :class:`Mp4Sink` wrote
    (the reported failure: ffmpeg 9 rejects the ``-vsync`` mediapy passes)."""
    import mediapy

    frames = _test_frames()
    path = tmp_path / "clip.mp4"
    sink = Mp4Sink(path, VideoOptions(size=(96, 64), fps=10.0))
    for f in frames:
        sink.add(f)
    assert sink.commit() == path
    video = mediapy.read_video(path)
    assert video.shape == (len(frames), 64, 96, 3)
    assert video.metadata.fps == pytest.approx(10.0)
    assert video.metadata.num_images == len(frames)
    # The same pixels as another decoder gives, and close to what was written.
    assert np.array_equal(video, np.stack(decoded_frames(path)))
    err = np.abs(video.astype(int) - np.stack(frames).astype(int))
    assert err.mean() < 4.0, err.mean()
    with mediapy.VideoReader(path) as reader:
        assert reader.num_images == len(frames) and reader.shape == (64, 96)
        assert sum(1 for _ in reader) == len(frames)
    assert "Video: h264" in ffprobe(path)


def test_ffmpeg_path_is_mediapys_ffmpeg():
    import mediapy

    exe = ffmpeg_path()
    assert mediapy.video_is_available()
    assert mediapy._get_ffmpeg_path() == exe


def test_vsync_is_written_as_fps_mode():
    assert backend.vsync_as_fps_mode(["-i", "x.mp4", "-vsync", "0", "-f", "null", "-"]) == \
        ["-i", "x.mp4", "-fps_mode", "passthrough", "-f", "null", "-"]
    assert backend.vsync_as_fps_mode(("-vsync", "vfr", "-vsync", "2", "-vsync", "1",
                                      "-vsync", "-1")) == \
        ["-fps_mode", "vfr", "-fps_mode", "vfr", "-fps_mode", "cfr", "-fps_mode", "auto"]
    assert backend.vsync_as_fps_mode(["-y", "out.mp4"]) == ["-y", "out.mp4"]


@pytest.mark.parametrize("accepts", [True, False])
def test_mediapy_arguments_change_only_for_an_ffmpeg_without_vsync(accepts, monkeypatch):
    seen = []
    fake = types.SimpleNamespace(_run_ffmpeg=lambda args, *a, **k: seen.append(list(args)),
                                 _get_ffmpeg_path=lambda: "/opt/ffmpeg")
    monkeypatch.setattr(backend, "accepts_vsync", lambda exe: accepts)
    backend._fps_mode_for_mediapy(fake)
    wrapped = fake._run_ffmpeg
    backend._fps_mode_for_mediapy(fake)  # once per process: no second wrapper
    assert fake._run_ffmpeg is wrapped
    fake._run_ffmpeg(["-i", "v.mp4", "-vsync", "vfr", "-"])
    fake._run_ffmpeg(["-y", "out.mp4"])
    vsync = ["-vsync", "vfr"] if accepts else ["-fps_mode", "vfr"]
    assert seen == [["-i", "v.mp4", *vsync, "-"], ["-y", "out.mp4"]]


def test_the_installed_ffmpeg_is_probed_for_vsync():
    exe = ffmpeg_path()
    assert isinstance(backend.accepts_vsync(exe), bool)
    assert backend.accepts_vsync("/nonexistent/ffmpeg") is True  # cannot tell: unchanged
