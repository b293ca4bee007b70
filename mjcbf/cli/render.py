"""``mjcbf render``: a video of a saved run directory; and the video options
``mjcbf run`` shares with it."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from .common import Command

if TYPE_CHECKING:
    from ..viz.render import VideoOptions


def add_video_arguments(p: argparse.ArgumentParser, *, required: bool = False) -> None:
    """``--video``, ``--size``, ``--fps``, ``--overwrite`` on an argparse parser."""
    p.add_argument("--video", type=Path, default=None, required=required, metavar="PATH.mp4",
                   help="write an H.264 mp4 rendered off-screen (MUJOCO_GL, default egl)")
    p.add_argument("--size", default="640x480", metavar="WxH",
                   help="frame size in pixels, both even (default 640x480)")
    p.add_argument("--fps", type=float, default=30.0,
                   help="frames per second of simulation time (default 30)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing file at --video")


def video_options(args: argparse.Namespace, progress: bool = False) -> "VideoOptions":
    """Validated :class:`~mjcbf.viz.render.VideoOptions` from parsed CLI
    arguments (``--size`` and ``--fps``; ``None`` means the default)."""
    from ..viz.render import VideoOptions, parse_size

    default = VideoOptions()
    size = default.size if args.size is None else parse_size(args.size)
    fps = default.fps if args.fps is None else args.fps
    return VideoOptions(size=size, fps=fps, progress=progress)


def _configure(p: argparse.ArgumentParser) -> None:
    p.description = "Render a saved run directory (scene.json + trajectory.npz) to an mp4."
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a directory written by "
                   "mjcbf run")
    add_video_arguments(p, required=True)
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")


def _handle(args: argparse.Namespace) -> int:
    from ..viz.render import check_backend, check_video_path, load_run_dir, render_run

    options = video_options(args, progress=not args.quiet)
    check_backend()
    check_video_path(args.video, overwrite=args.overwrite)
    load_run_dir(args.run_dir)  # cheap checks before building anything
    stats = render_run(args.run_dir, args.video, options, overwrite=args.overwrite)
    if not args.quiet:
        print(f"wrote {args.video}: {stats.frames} frames {options.width}x{options.height} "
              f"@ {options.fps:g} fps in {stats.render_seconds:.1f} s")
    return 0


COMMAND = Command(
    help="render an mp4 of a saved run directory",
    description="Replay RUN_DIR's trajectory in its rebuilt world and render an H.264 mp4 "
                "off-screen (contacts in red, trails, velocity arrows).",
    configure=_configure, handler=_handle)

__all__ = ["COMMAND", "add_video_arguments", "video_options"]
