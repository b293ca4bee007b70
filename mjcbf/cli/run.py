"""``mjcbf run``: simulate one scene and write its run directory."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import Command, add_scene_arguments, load_cli_scene


def _configure_run(p: argparse.ArgumentParser) -> None:
    add_scene_arguments(p)
    p.add_argument("--out", type=Path, default=None,
                   help="run directory (default runs/<scene>-<method>-s<seed>)")
    p.add_argument("--callback", action="store_true",
                   help="run the controller through mujoco.set_mjcb_control")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--video", type=Path, default=None, metavar="PATH.mp4",
                   help="also render an H.264 mp4 off-screen (MUJOCO_GL, default egl)")
    p.add_argument("--size", default=None, metavar="WxH",
                   help="video frame size in pixels, both even (default 640x480)")
    p.add_argument("--fps", type=float, default=None,
                   help="video frames per second of simulation time (default 30)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing file at --video")


def _run(args: argparse.Namespace) -> int:
    from ..errors import MjcbfError
    from ..rundir import check_run_dir, default_run_dir
    from ..sim import run, write_run

    if args.video is None:  # video options without a video would be silently ignored
        for flag, value in (("--size", args.size), ("--fps", args.fps),
                            ("--overwrite", args.overwrite or None)):
            if value is not None:
                raise MjcbfError(f"{flag}: applies to the video only; add --video PATH.mp4")
    job = None
    if args.video is not None:  # validate backend, size, fps and path before simulating
        from ..viz.render import VideoJob
        from .render import video_options

        job = VideoJob(args.video, video_options(args), overwrite=args.overwrite)
    scene = load_cli_scene(args)
    out = args.out or default_run_dir(scene.name, scene.method, scene.seed, agents=args.agents,
                                      overrides=args.overrides)
    check_run_dir(out)
    if job is None:
        result = run(scene, use_callback=args.callback, progress=not args.quiet)
        write_run(result, scene, out)
    else:
        try:  # the mp4 is moved into place only after the run directory is written
            result = job.run(scene, use_callback=args.callback, progress=not args.quiet)
            write_run(result, scene, out)
            stats = job.commit()
        finally:
            job.abort()
    if not args.quiet:
        print(summary(result.metrics, out))
        if job is not None:
            from ..viz.render import video_summary

            print(video_summary(job.path, job.options, stats))
    return 0


def summary(m: dict, out: Path | None = None) -> str:
    """A one-screen text summary of a run's metrics."""
    ep = f"{m['episode_time']:.2f} s" if m["episode_time"] is not None else "not reached"
    lines = [
        f"scene {m['scene']}  method {m['method']}  seed {m['seed']}  agents {m['agents']}"
        f"  dt {m['timestep']} s",
        f"  success            {m['success']}   (episode time {ep}, simulated {m['sim_time']:.2f} s,"
        f" {m['steps']} steps)",
        f"  collisions         {m['collisions']} agent-agent, {m['obstacle_collisions']}"
        f" agent-obstacle   (MuJoCo contacts, true radii)",
        f"  min clearance      {_fmt(m['min_clearance'])} m agents,"
        f" {_fmt(m['min_obstacle_clearance'])} m obstacles",
        f"  QP                 {m['qp_solves']} PIQP solves"
        f" (+{m.get('closed_form_solves', 0)} exact closed-form), {m['qp_failures']} failed"
        f" ({m['fallback_relaxed']} relaxed, {m['fallback_brake']} braked),"
        f" {m['hard_row_violations']} hard-row violations",
        f"  controller time    {m['controller_time_us']['mean']:.1f} us mean,"
        f" {m['controller_time_us']['p95']:.1f} us p95 per agent-step;"
        f" QP {m['qp_time_us']['mean']:.1f} us mean per solve",
        f"  wall time          {m['wall_time_s']:.2f} s"
        + (f" (+{m['controller_setup_s']:.1f} s controller setup: numba kernels compiled,"
           f" cached for later runs)" if m.get("controller_setup_s", 0.0) > 1.0 else ""),
    ]
    if out is not None:
        lines.append(f"  wrote              {out}/metrics.json, {out}/trajectory.npz")
    return "\n".join(lines)


def _fmt(x) -> str:
    return "n/a" if x is None else f"{x:.3f}"


COMMAND = Command(
    help="simulate a scene; write metrics, trajectory and optionally a video",
    description="Simulate a scene file or a built-in formation with its method, count MuJoCo "
                "contacts on the true geometry, and write a run directory.",
    configure=_configure_run, handler=_run)
