"""``mjcbf run``: simulate one scene and write its run directory."""

from __future__ import annotations

import argparse
import sys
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
    p.add_argument("--check", action="store_true",
                   help="exit with status 1 unless the run is a collision-free success "
                        "(every agent at its goal, no MuJoCo contact): a physics-checked "
                        "collision test for CI")


def _run(args: argparse.Namespace) -> int:
    from ..errors import MjcbfError
    from ..rundir import check_run_dir, default_run_dir, marker_meta
    from ..sim import run
    from ..sim.output import scene_source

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
    if args.out is None:
        # (the default name says the scene's name, not its file: another file of
        # the same name would replace that run)
        theirs = marker_meta(out).get("scene_source")
        if theirs is not None and theirs != scene_source(scene):
            raise MjcbfError(f"--out: {out} holds a run of another scene file ({theirs}) with "
                             f"the same name; pass --out to choose a directory")
    if job is not None:
        video = Path(args.video).resolve()
        if video == Path(out).resolve() or Path(out).resolve() in video.parents:
            raise MjcbfError(f"--video: {args.video} is inside the run directory {out}; "
                             f"write it elsewhere")
    if not args.quiet:
        from ..qp import kernels_cached
        from ..vehicles import get_vehicle

        inputs = tuple({get_vehicle(a.dynamics).nu for a in scene.agents})
        if scene.method in ("cbfvo", "hvo", "cbf") and not kernels_cached(inputs):
            print("mjcbf: compiling the controller's numba kernels (first run only; "
                  "cached for later runs)", file=sys.stderr, flush=True)
    if job is None:
        result = run(scene, use_callback=args.callback, progress=not args.quiet)
        out = _write(result, scene, out)
    else:
        try:  # the mp4 is moved into place only after the run directory is written
            result = job.run(scene, use_callback=args.callback, progress=not args.quiet)
            out = _write(result, scene, out)
            stats = job.commit()
        finally:
            job.abort()
    m = result.metrics
    if not args.quiet:
        print(summary(m, out))
        if job is not None:
            from ..viz.render import video_summary

            print(video_summary(job.path, job.options, stats))
    if m["outcome"] == "interrupted":
        return 130
    if args.check and not passed(m):
        print(f"mjcbf: check failed: outcome {m['outcome']},"
              f" {_n(m['collisions'], 'agent-agent contact')},"
              f" {_n(m['obstacle_collisions'], 'agent-obstacle contact')}", file=sys.stderr)
        return 1
    return 0


def _write(result, scene, out):
    """Write the run directory at ``out``; an interrupted run does not replace
    a run already there (a finished one would be lost): it goes to
    ``<out>-interrupted`` instead. Returns the directory written."""
    from ..rundir import read_marker
    from ..sim import write_run

    out = Path(out)
    if result.metrics["outcome"] == "interrupted" and read_marker(out):
        kept, out = out, out.with_name(out.name + "-interrupted")
        print(f"mjcbf: interrupted: the run already in {kept} is kept; this one goes to "
              f"{out}", file=sys.stderr)
    write_run(result, scene, out)
    return out


def passed(m: dict) -> bool:
    """A collision-free success: every controlled agent at its goal and no
    MuJoCo contact (``--check``)."""
    return m["outcome"] == "success" and m["collisions"] == 0 and m["obstacle_collisions"] == 0


def _n(count: int, word: str) -> str:
    """``"1 contact"``, ``"2 contacts"``."""
    return f"{count} {word}" + ("" if count == 1 else "s")


def safety_claim(m: dict) -> str:
    """Whether the braking barrier held by construction or only by margin."""
    from ..sim.metrics import CONSTRUCTIVE_BARRIERS

    if m["min_h_c"] is None:
        return "no pair came near (no braking barrier evaluated)"
    joint = m.get("joint_resolved", 0)
    solved = (m["qp_failures"] == joint and m["fallback_relaxed"] == 0
              and m["fallback_brake"] == 0 and m["hard_row_violations"] == 0
              and m["min_h_c"] >= 0.0)
    modes = m.get("barrier_modes")
    instants = sorted(set(modes or ()) - CONSTRUCTIVE_BARRIERS)
    if solved and instants:
        return (f"not by construction: the {' and '.join(instants)} barrier holds at the "
                f"control instants only; every exact QP solved, no fallback, min h_c "
                f"{m['min_h_c']:.3f} m >= 0 at those instants (docs/safety.md)")
    if solved:
        how = (f"every exact QP solved or, {_n(joint, 'time')}, its conflict solved jointly "
               "with the neighbours" if joint else "every exact QP solved")
        return f"by construction: {how}, no fallback, min h_c {m['min_h_c']:.3f} m >= 0"
    conflicts = m.get("qp_conflicts", 0)
    contacts = m.get("collisions", 0) + m.get("obstacle_collisions", 0)
    infeasible = m.get("joint_infeasible", 0)
    failures = (f", {_n(m['qp_failures'], 'QP failure')}" if m["qp_failures"] else "") \
        + (f" ({conflicts} certified conflicts of safe rows)" if conflicts else "") \
        + (f", {infeasible} with no admissible input for the agent and its neighbours "
           "(Farkas-certified)" if infeasible else "")
    if m["min_h_c"] >= 0.0:
        return (f"not by construction{failures}, answered by the fallback; min h_c "
                f"{m['min_h_c']:.3f} m >= 0 held at every step")
    return (f"by margin only: min h_c {m['min_h_c']:.3f} m < 0{failures}"
            + ("; zero contacts then rest on the 10 % inflation of the radii" if contacts == 0
               else ""))


def summary(m: dict, out: Path | None = None) -> str:
    """A one-screen text summary of a run's metrics; the first line states the
    outcome with its reason."""
    lines = [
        f"{m['scene']} [{m['method']}] seed {m['seed']}, {m['agents']} agents, dt {m['timestep']} s:"
        f" {m['outcome']} ({m['outcome_reason']})",
        f"  contacts         {_n(m['collisions'], 'agent-agent contact')},"
        f" {_n(m['obstacle_collisions'], 'agent-obstacle contact')} (MuJoCo, true geometry);"
        f" min clearance {_fmt(m['min_clearance'])} to agents,"
        f" {_fmt(m['min_obstacle_clearance'])} to obstacles",
        f"  simulated        {m['sim_time']:.2f} s in {_n(m['steps'], 'step')}",
    ]
    if m.get("floor_contacts") is not None:
        lines.insert(2, f"  floor            {_n(m['floor_contacts'], 'floor contact')} after "
                        f"leaving the floor (3-D, geometric)")
    qp = m["qp_solves"] + m.get("closed_form_solves", 0) + m.get("exact_solves", 0) > 0
    if qp:
        lines += [
            f"  QP               {_n(m['qp_solves'], 'PIQP solve')},"
            + (f" {_n(m['exact_solves'], 'exact-solver solve')}," if m.get("exact_solves") else "")
            + f" {m.get('closed_form_solves', 0)} answered by a shortcut;"
            f" {m['qp_failures']} failed ("
            + (f"{m['joint_resolved']} solved jointly, " if m.get("joint_resolved") else "")
            + f"{m['fallback_relaxed']} relaxed, {m['fallback_brake']} braked);"
            f" {_n(m['hard_row_violations'], 'hard-row violation')}",
            f"  safety           {safety_claim(m)}",
            f"  controller time  {m['controller_time_us']['mean']:.1f} us mean,"
            f" {m['controller_time_us']['p95']:.1f} us p95 per agent-step;"
            f" PIQP {m['qp_time_us']['mean']:.1f} us mean per solve"
            + (f"; {m['stretch_steps']} of {m['steps']} steps in compiled stretches"
               if m.get("stretch_steps") else ""),
        ]
    else:
        lines.append(f"  controller time  {m['controller_time_us']['mean']:.1f} us mean,"
                     f" {m['controller_time_us']['p95']:.1f} us p95 per agent-step")
    setup = m.get("controller_setup_s", 0.0)
    lines.append(f"  wall time        {m['wall_time_s']:.2f} s"
                 + (f" (+{setup:.1f} s controller setup: numba kernels compiled, cached for "
                    f"later runs)" if setup > 1.0 else ""))
    if out is not None:
        lines.append(f"  wrote            {out}/ (metrics.json, trajectory.npz, scene.json)")
    return "\n".join(lines)


def _fmt(x) -> str:
    return "n/a" if x is None else f"{x:.3f} m"


COMMAND = Command(
    help="simulate a scene; write metrics, trajectory and optionally a video",
    description="Simulate a scene file or a built-in formation with its method, count MuJoCo "
                "contacts on the true geometry, and write a run directory.",
    configure=_configure_run, handler=_run)
