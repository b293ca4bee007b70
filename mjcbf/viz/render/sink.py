"""Where frames go: an H.264 mp4 written atomically (:class:`Mp4Sink`), or a
list in memory (:class:`FrameList`). A sink has ``add(frame)``, ``commit()``
and ``abort()``."""

from __future__ import annotations

import os
import signal
import tempfile
import time
from pathlib import Path

import numpy as np

from ...errors import RenderError
from ...rundir import check_output_file, publish
from .backend import ffmpeg_path
from .options import VideoOptions


def check_video_path(path: str | Path, *, overwrite: bool = False) -> Path:
    """Fail before simulating if an mp4 cannot be written at ``path``; an
    existing file there is replaced only with ``overwrite``."""
    return check_output_file(path, "--video", (".mp4",), RenderError, overwrite=overwrite)


class Mp4Sink:
    """Frames -> H.264 mp4, written to a temporary file beside ``path``.

    :meth:`commit` moves it into place; :meth:`abort` (also on any error)
    removes it, so a failure leaves nothing half-written. An existing file at
    ``path`` is replaced only with ``overwrite`` (checked again at commit).
    """

    def __init__(self, path: str | Path, options: VideoOptions, *, overwrite: bool = False):
        import mediapy

        self.overwrite = overwrite
        self.path = check_video_path(path, overwrite=overwrite)
        ffmpeg_path()
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".mp4",
                                   dir=self.path.resolve().parent)
        os.close(fd)
        self.tmp = Path(tmp)
        self.frames = 0
        self.encode_seconds = 0.0
        self._writer = mediapy.VideoWriter(self.tmp, (options.height, options.width),
                                           codec="h264", fps=options.fps)
        # ffmpeg starts with SIGINT blocked (a child inherits the mask): a
        # terminal's Ctrl-C reaches the whole process group, and an ffmpeg
        # killed by it would lose the video of a run that ends "interrupted".
        block = hasattr(signal, "pthread_sigmask")
        if block:
            mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            self._writer.__enter__()
        except BaseException:
            self.tmp.unlink(missing_ok=True)
            raise
        finally:
            if block:
                signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        self._open = True

    def add(self, frame: np.ndarray) -> None:
        t = time.perf_counter()
        self._writer.add_image(frame)
        self.encode_seconds += time.perf_counter() - t
        self.frames += 1

    def _close_writer(self, exc: BaseException | None = None) -> None:
        if self._open:
            self._open = False
            if exc is None:
                self._writer.__exit__(None, None, None)
            else:
                self._writer.__exit__(type(exc), exc, exc.__traceback__)

    def commit(self) -> Path:
        t = time.perf_counter()
        try:
            self._close_writer()
        except Exception as exc:
            self.abort()
            raise RenderError(f"--video: ffmpeg failed writing {self.path} "
                              f"({str(exc).splitlines()[0] if str(exc) else exc})")
        self.encode_seconds += time.perf_counter() - t
        try:  # a file may have appeared there while rendering
            check_video_path(self.path, overwrite=self.overwrite)
        except RenderError:
            self.abort()
            raise
        publish(self.tmp, self.path)
        return self.path

    def abort(self) -> None:
        try:
            self._close_writer(RuntimeError("aborted"))
        except Exception:
            pass
        self.tmp.unlink(missing_ok=True)


class FrameList:
    """A sink that keeps frames in memory (tests, notebooks)."""

    def __init__(self) -> None:
        self.frames: list[np.ndarray] = []

    def add(self, frame: np.ndarray) -> None:
        self.frames.append(frame.copy())

    def commit(self) -> list[np.ndarray]:
        return self.frames

    def abort(self) -> None:
        pass


__all__ = ["Mp4Sink", "FrameList", "check_video_path"]
