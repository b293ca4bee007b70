"""Regenerate ``docs/circle12_frame.png``: the README's frame of the 12-agent
circle swap at t = 8 s, rendered off-screen from a fresh run.

Usage::

    python scripts/readme_frame.py [--out docs/circle12_frame.png] [--time 8]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from _args import nonnegative_float  # noqa: E402  (scripts/_args.py)
from _output import add_overwrite, check_outputs  # noqa: E402  (scripts/_output.py)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "circle12_frame.png",
                    help="the PNG image to write [docs/circle12_frame.png]")
    ap.add_argument("--time", type=nonnegative_float, default=8.0,
                    help="simulation time of the frame [s]")
    add_overwrite(ap)
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)

    import mediapy

    import mjcbf
    from mjcbf.viz.render import FrameList, VideoOptions, render_run

    scene = mjcbf.load_scene(ROOT / "scenes" / "circle12.toml")
    with tempfile.TemporaryDirectory() as tmp:
        run_dir = mjcbf.write_run(mjcbf.run(scene), scene, Path(tmp) / "run")
        options = VideoOptions()
        sink = FrameList()
        render_run(run_dir, None, options, sink=sink)
        k = int(round(args.time * options.fps))
        if k >= len(sink.frames):
            print(f"readme_frame.py: --time {args.time}: the run ends before it", file=sys.stderr)
            return 2
        frame = sink.frames[k]
        from mjcbf.rundir import write_file

        write_file(args.out, lambda tmp: mediapy.write_image(str(tmp), frame))
    print(f"wrote {args.out} (frame {k} of {len(sink.frames)}, t = {k / options.fps:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
