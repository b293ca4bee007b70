"""The programs a video needs: the OpenGL backend MuJoCo renders with
(``MUJOCO_GL``) and the ffmpeg that encodes and decodes mp4s, each checked
with a one-line :class:`~mjcbf.errors.RenderError` naming what to install."""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import sys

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
    """The ffmpeg that mediapy uses: one on ``PATH``, else imageio-ffmpeg's binary.

    Sets it as mediapy's ffmpeg (``mediapy.set_ffmpeg``) so that mediapy's
    writer and reader use the same program, and lets ``mediapy.read_video``
    read with an ffmpeg that no longer accepts ``-vsync`` (ffmpeg >= 9).
    """
    import mediapy

    exe = shutil.which("ffmpeg")
    if exe is None:
        try:
            import imageio_ffmpeg
            exe = imageio_ffmpeg.get_ffmpeg_exe()
        except Exception as exc:  # ImportError or its own RuntimeError
            raise RenderError(f"ffmpeg: not on PATH and imageio-ffmpeg has none ({exc})")
    mediapy.set_ffmpeg(exe)
    _fps_mode_for_mediapy(mediapy)
    return exe


# mediapy (<= 1.2.7) reads videos with ``-vsync``, which ffmpeg 9 removed;
# ``-fps_mode`` (ffmpeg >= 5.1) is the same setting under its new name.
_VSYNC_TO_FPS_MODE = {"-1": "auto", "0": "passthrough", "1": "cfr", "2": "vfr"}


@functools.lru_cache(maxsize=None)
def accepts_vsync(exe: str) -> bool:
    """Whether the ffmpeg at ``exe`` still knows the ``-vsync`` option."""
    try:
        proc = subprocess.run([exe, "-hide_banner", "-loglevel", "quiet", "-vsync", "0",
                               "-version"], capture_output=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return True  # cannot tell: leave mediapy's arguments alone
    return proc.returncode == 0


def _fps_mode_for_mediapy(mediapy) -> None:
    """Make ``mediapy.read_video`` / ``VideoReader`` work with an ffmpeg
    without ``-vsync``: their ``-vsync`` arguments are passed as ``-fps_mode``.

    mediapy starts every ffmpeg through its module function ``_run_ffmpeg``;
    that one function is wrapped, once per process. The arguments change only
    when the ffmpeg mediapy is set to rejects ``-vsync``.
    """
    run = getattr(mediapy, "_run_ffmpeg", None)
    find = getattr(mediapy, "_get_ffmpeg_path", None)
    if run is None or find is None or getattr(run, "_mjcbf_fps_mode", False):
        return

    @functools.wraps(run)
    def _run_ffmpeg(ffmpeg_args, *args, **kwargs):
        if "-vsync" in ffmpeg_args:
            try:
                exe = find()
            except RuntimeError:  # no ffmpeg: let mediapy say so
                exe = None
            if exe is not None and not accepts_vsync(exe):
                ffmpeg_args = vsync_as_fps_mode(ffmpeg_args)
        return run(ffmpeg_args, *args, **kwargs)

    _run_ffmpeg._mjcbf_fps_mode = True  # type: ignore[attr-defined]
    mediapy._run_ffmpeg = _run_ffmpeg


def vsync_as_fps_mode(argv) -> list[str]:
    """ffmpeg arguments with every ``-vsync VALUE`` written as ``-fps_mode VALUE``
    (numeric values by name: 0 passthrough, 1 cfr, 2 vfr, -1 auto)."""
    out: list[str] = []
    it = iter(list(argv))
    for arg in it:
        if arg == "-vsync":
            value = str(next(it, "auto"))
            out += ["-fps_mode", _VSYNC_TO_FPS_MODE.get(value, value)]
        else:
            out.append(arg)
    return out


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
           "accepts_vsync", "vsync_as_fps_mode"]
