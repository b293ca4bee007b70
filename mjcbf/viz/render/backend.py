"""The programs a video needs: the OpenGL backend MuJoCo renders with
(``MUJOCO_GL``) and the ffmpeg that encodes and decodes mp4s, each checked
with a one-line :class:`~mjcbf.errors.RenderError` naming what to install."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess

import mujoco

from ... import headless
from ...errors import RenderError

KNOWN_GL_BACKENDS = ("egl", "osmesa", "glfw", "glx")
"""Values of ``MUJOCO_GL`` that MuJoCo accepts on Linux for rendering."""


def check_backend() -> str:
    """The OpenGL backend from ``MUJOCO_GL``; a one-line error if unknown.

    MuJoCo reads ``MUJOCO_GL`` once, when it is imported. A value it does not
    know makes ``import mujoco`` itself fail; a value set later in the process
    (for instance by a test) is checked here so that the message is the same.
    """
    failed = headless.GL_ERROR  # import mujoco failed on MUJOCO_GL (mjcbf/headless.py)
    if failed:
        bad, reason = failed
        if bad.strip().lower() in KNOWN_GL_BACKENDS:
            raise RenderError(f"MUJOCO_GL={bad}: the OpenGL backend cannot be loaded ({reason});"
                              f" install libegl1 for MUJOCO_GL=egl or libosmesa6 for "
                              f"MUJOCO_GL=osmesa")
        backend = bad.strip().lower()
    else:
        backend = os.environ.get("MUJOCO_GL", "egl").strip().lower()
    if backend in ("disable", "disabled", "off", "false", "0"):
        raise RenderError(f"MUJOCO_GL={backend} turns rendering off (unset it or use egl; "
                          f"headless: egl needs libegl1, osmesa needs libosmesa6)")
    if backend in ("", "enable", "enabled", "on", "true", "1"):
        return "glfw"  # what MuJoCo picks for these values
    if backend not in KNOWN_GL_BACKENDS:
        raise RenderError(f"MUJOCO_GL: unknown backend {backend!r} (use one of "
                          f"{', '.join(KNOWN_GL_BACKENDS)}; headless: egl needs libegl1, "
                          f"osmesa needs libosmesa6)")
    return backend


def ffmpeg_path() -> str:
    """The ffmpeg that mediapy uses, set as mediapy's (``mediapy.set_ffmpeg``) so that
    mediapy's writer and reader use the same program.

    One on ``PATH`` if it accepts ``-vsync``, else imageio-ffmpeg's binary (if it
    has none, the one on ``PATH`` all the same). ``mediapy.read_video`` (<= 1.2.7)
    passes ``-vsync``, which ffmpeg 9 removed; the imageio-ffmpeg releases the
    project pins (< 0.8) ship an ffmpeg that still accepts it.
    """
    import mediapy

    on_path = shutil.which("ffmpeg")
    exe = on_path
    if on_path is None or not accepts_vsync(on_path):
        try:
            import imageio_ffmpeg
            bundled = imageio_ffmpeg.get_ffmpeg_exe()
        except Exception as exc:  # ImportError or its own RuntimeError
            if on_path is None:
                raise RenderError(f"ffmpeg: not on PATH and imageio-ffmpeg has none ({exc})")
            bundled = None
        # If neither can serve mediapy.read_video, the user's own ffmpeg is kept.
        if bundled is not None and (on_path is None or accepts_vsync(bundled)):
            exe = bundled
    mediapy.set_ffmpeg(exe)
    return exe


@functools.lru_cache(maxsize=None)
def accepts_vsync(exe: str) -> bool:
    """Whether the ffmpeg at ``exe`` still knows the ``-vsync`` option."""
    try:
        proc = subprocess.run([exe, "-hide_banner", "-loglevel", "quiet", "-vsync", "0",
                               "-version"], capture_output=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return True  # cannot tell: no reason to prefer another ffmpeg
    return proc.returncode == 0


def open_renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    """A ``mujoco.Renderer``, or a one-line :class:`RenderError` naming what to install."""
    backend = check_backend()
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except ValueError as exc:  # framebuffer too small: MuJoCo's own multi-line advice
        raise RenderError(f"--size: {width}x{height}: {str(exc).splitlines()[0]}")
    except Exception as exc:  # ImportError, FatalError, AttributeError (no libGL), ...
        first = (str(exc).splitlines() or [exc.__class__.__name__])[0]
        raise RenderError(
            f"MUJOCO_GL={backend}: cannot create an OpenGL context "
            f"({exc.__class__.__name__}: {first}); install libegl1 for MUJOCO_GL=egl or "
            f"libosmesa6 for MUJOCO_GL=osmesa")


__all__ = ["KNOWN_GL_BACKENDS", "check_backend", "ffmpeg_path", "open_renderer",
           "accepts_vsync"]
