"""Command line: ``mjcbf run``.

Every user error ends in one line ``mjcbf: error: <field>: <problem>`` on
stderr and exit status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Callable, Sequence

from .errors import MjcbfError

EXIT_USAGE = 2

_SUBCOMMANDS: dict[str, tuple[Callable[[argparse.ArgumentParser], None],
                              Callable[[argparse.Namespace], int]]] = {}


def register_command(name: str, configure: Callable[[argparse.ArgumentParser], None],
                     handler: Callable[[argparse.Namespace], int]) -> None:
    """Add a subcommand (later features: ``render``, ``plot``, ``sweep``)."""
    _SUBCOMMANDS[name] = (configure, handler)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2, like every other error
        raise MjcbfError(f"{self.prog}: {message}")


def _configure_run(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene file (.toml) or a built-in formation (circle)")
    p.add_argument("--agents", type=int, default=None,
                   help="number of agents of a built-in formation")
    p.add_argument("--seed", type=int, default=None, help="replaces the scene's seed")
    p.add_argument("--method", default=None, help="replaces the scene's method")
    p.add_argument("--out", type=Path, default=None,
                   help="run directory (default runs/<scene>-<method>-s<seed>)")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="KEY=VALUE",
                   help="override a scene key, e.g. params.alpha_vo=10 or timestep=0.01")
    p.add_argument("--callback", action="store_true",
                   help="run the controller through mujoco.set_mjcb_control")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.add_argument("--video", type=Path, default=None, metavar="PATH.mp4",
                   help="also render an H.264 mp4 off-screen (MUJOCO_GL, default egl)")
    p.add_argument("--size", default="640x480", metavar="WxH",
                   help="video frame size in pixels, both even (default 640x480)")
    p.add_argument("--fps", type=float, default=30.0,
                   help="video frames per second of simulation time (default 30)")


def load_cli_scene(args: argparse.Namespace):
    from .scene import builtin_scene, load_scene

    src: object = args.scene
    path = Path(args.scene)
    if not path.suffix and not path.exists():
        src = builtin_scene(args.scene, args.agents)
    elif args.agents is not None:
        args.overrides = [f"formation.agents={args.agents}"] + list(args.overrides)
    return load_scene(src, overrides=args.overrides, seed=args.seed, method=args.method)


def _run(args: argparse.Namespace) -> int:
    from .rundir import check_run_dir
    from .sim import run, write_run

    if args.seed is not None and args.seed < 0:
        raise MjcbfError(f"--seed: must be >= 0, got {args.seed}")
    job = None
    if args.video is not None:  # validate backend, size, fps and path before simulating
        from .render import VideoJob, video_options

        job = VideoJob(args.video, video_options(args))
    scene = load_cli_scene(args)
    out = args.out or Path("runs") / f"{scene.name}-{scene.method}-s{scene.seed}"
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
            from .render import video_summary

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


register_command("run", _configure_run, _run)


def _configure_render(p: argparse.ArgumentParser) -> None:
    from .render import configure_render
    configure_render(p)


def _render(args: argparse.Namespace) -> int:
    from .render import handle_render
    return handle_render(args)


def _configure_plot(p: argparse.ArgumentParser) -> None:
    from .plot import configure_plot
    configure_plot(p)


def _plot(args: argparse.Namespace) -> int:
    from .plot import handle_plot
    return handle_plot(args)


register_command("render", _configure_render, _render)  # mjcbf.render
register_command("plot", _configure_plot, _plot)  # mjcbf.plot (matplotlib imported on use)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="mjcbf", description="CBF-VO multi-agent collision avoidance in "
                                               "MuJoCo")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, (configure, _) in _SUBCOMMANDS.items():
        configure(sub.add_parser(name))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    os.environ.setdefault("MUJOCO_GL", "egl")
    _load_plugins()
    try:
        args = build_parser().parse_args(argv)
        return _SUBCOMMANDS[args.command][1](args)
    except MjcbfError as exc:
        print(f"mjcbf: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("mjcbf: interrupted", file=sys.stderr)
        return 130


def _load_plugins() -> None:
    """Import the modules that register subcommands, methods and vehicles."""
    import importlib

    for mod in ("mjcbf.plugins",):
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
