"""Quadrotor swaps: success, contacts, crashes, tracking error, tilt, per seed.

Usage: python scripts/quad_sweep.py quad4,quad8 quadrotor,quad_plan30_ctrl10 0,1,2 [key=value ...]

A dynamics name ``quad_plan<A>_ctrl<B>`` is the quadrotor whose input polytope
assumes a tilt limit of A degrees while its attitude controller clips at B
degrees (registered here at run time); trailing arguments are scene overrides.
Prints one line per run (scripts/quad_results.py reads them).
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _args import nonnegative_int, run_main, scene_stem  # noqa: E402  (scripts/_args.py)

ROOT = Path(__file__).resolve().parents[1]
_VARIANT = re.compile(r"quad_plan(\d+(?:\.\d*)?)_ctrl(\d+(?:\.\d*)?)$")


def names(kind):
    """An argparse type: a comma-separated list, each item checked by ``kind``."""
    def parse(text: str) -> list:
        items = [s for s in text.split(",") if s]
        if not items:
            raise argparse.ArgumentTypeError("empty list")
        return [kind(s) for s in items]
    return parse


def dynamics(text: str) -> str:
    """``quadrotor`` or ``quad_plan<A>_ctrl<B>`` (tilt limits in degrees)."""
    if text != "quadrotor" and not _VARIANT.match(text):
        raise argparse.ArgumentTypeError(
            f"{text!r} is neither 'quadrotor' nor quad_plan<A>_ctrl<B> (degrees)")
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenes", type=names(scene_stem), help="comma-separated stems of scenes/*.toml")
    ap.add_argument("dynamics", type=names(dynamics),
                    help="comma-separated: quadrotor, quad_plan<A>_ctrl<B>")
    ap.add_argument("seeds", type=names(nonnegative_int), help="comma-separated seeds, e.g. 0,1,2")
    ap.add_argument("overrides", nargs="*", metavar="key=value", help="scene overrides")
    args = ap.parse_args(argv)

    from mjcbf.scenefile import load_scene
    from mjcbf.sim import run
    from mjcbf.vehicles import VEHICLES
    from mjcbf.vehicles.quadrotor import Quadrotor

    for name in args.dynamics:
        m = _VARIANT.match(name)
        if m and name not in VEHICLES:
            cls = type(name, (Quadrotor,), {"name": name, "tilt_max": float(m[1]),
                                            "tilt_ctrl": float(m[2])})
            VEHICLES.register(name, cls)
    print("scene dyn seed outcome t_ep coll min_clear qpfail brake crash track_mean track_p95 "
          "track_max tilt_max sat")
    for sc in args.scenes:
        for dyn in args.dynamics:
            for s in args.seeds:
                scene = load_scene(ROOT / "scenes" / f"{sc}.toml", seed=s,
                                   overrides=[f"dynamics={dyn}", *args.overrides])
                t = time.time()
                m = run(scene).metrics
                q = m["quadrotor"]
                print(sc, dyn, s, m["outcome"], m["episode_time"], m["collisions"],
                      round(m["min_clearance"], 4), m["qp_failures"], m["fallback_brake"],
                      q["crashes"], round(q["track_err_mean"], 3), round(q["track_err_p95"], 2),
                      round(q["track_err_max"], 2), round(q["tilt_max_deg"], 1),
                      q["thrust_saturated_steps"], f"wall {time.time() - t:.1f}s", flush=True)
    return 0


if __name__ == "__main__":
    run_main(main, errors=True)
