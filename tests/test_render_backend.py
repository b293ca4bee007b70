"""What a video needs: the OpenGL backend (one-line errors naming what to
install) and ffmpeg (mp4s that mediapy, as installed, reads back)."""

from __future__ import annotations

import numpy as np
import pytest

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


def test_the_pinned_imageio_ffmpeg_accepts_vsync():
    """pyproject pins imageio-ffmpeg < 0.8: its ffmpeg (7.x) still takes the
    ``-vsync`` that mediapy.read_video passes (0.8 bundles ffmpeg 9, which does not)."""
    import imageio_ffmpeg

    assert backend.accepts_vsync(imageio_ffmpeg.get_ffmpeg_exe())


@pytest.mark.parametrize("on_path,path_ok,bundled,bundled_ok,expected", [
    ("/usr/bin/ffmpeg", True, "/iio/ffmpeg", True, "/usr/bin/ffmpeg"),   # PATH first
    ("/usr/bin/ffmpeg", False, "/iio/ffmpeg", True, "/iio/ffmpeg"),      # PATH lacks -vsync
    ("/usr/bin/ffmpeg", False, "/iio/ffmpeg", False, "/usr/bin/ffmpeg"),  # neither: user's
    ("/usr/bin/ffmpeg", False, None, None, "/usr/bin/ffmpeg"),           # no bundled binary
    (None, None, "/iio/ffmpeg", False, "/iio/ffmpeg"),                   # the only one
])
def test_ffmpeg_path_prefers_an_ffmpeg_mediapy_can_read_with(
        on_path, path_ok, bundled, bundled_ok, expected, monkeypatch):
    import imageio_ffmpeg
    import mediapy

    def get_exe():
        if bundled is None:
            raise RuntimeError("no ffmpeg exe could be found")
        return bundled

    chosen = []
    monkeypatch.setattr(backend.shutil, "which", lambda name: on_path)
    monkeypatch.setattr(backend, "accepts_vsync",
                        lambda exe: {on_path: path_ok, bundled: bundled_ok}[exe])
    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", get_exe)
    monkeypatch.setattr(mediapy, "set_ffmpeg", chosen.append)
    assert ffmpeg_path() == expected
    assert chosen == [expected]


def test_no_ffmpeg_at_all_is_one_line(monkeypatch):
    import imageio_ffmpeg

    def get_exe():
        raise RuntimeError("no ffmpeg exe could be found")

    monkeypatch.setattr(backend.shutil, "which", lambda name: None)
    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", get_exe)
    with pytest.raises(RenderError) as exc:
        ffmpeg_path()
    assert str(exc.value) == ("ffmpeg: not on PATH and imageio-ffmpeg has none "
                              "(no ffmpeg exe could be found)")


def test_the_installed_ffmpeg_is_probed_for_vsync():
    exe = ffmpeg_path()
    assert isinstance(backend.accepts_vsync(exe), bool)
    assert backend.accepts_vsync("/nonexistent/ffmpeg") is True  # cannot tell: unchanged
