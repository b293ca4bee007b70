"""Sphere swaps in 3-D (``mjcbf run sphere --agents N``) over a few seeds, and
the controller time of sphere16 against the planar circle16 in one process.

Per run: success, MuJoCo contacts, contacts recomputed from ``trajectory.npz``
(centre distance < sum of true radii at a recorded step), QP failures, min
``h_c``, episode time. Timing: ``compute_us_per_agent_step`` of
``scenes/sphere16.toml`` and of ``scenes/circle12.toml`` with 16 agents
(same parameters: alpha_vo = 100, 5 m, 0.5 m agents), interleaved, so that a
loaded machine affects both alike; only the ratio is meaningful there.

Usage::

    python scripts/sphere_swaps.py --agents 8 16 --seeds 3
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np

import mjcbf
from mjcbf.scenefile import load_scene, scene_source
from _args import positive_int  # noqa: E402  (scripts/_args.py)

ROOT = Path(__file__).resolve().parents[1]


def recomputed_contacts(traj) -> int:
    """Recorded steps with some pair closer than the sum of true radii."""
    pos, r = np.asarray(traj["pos"]), np.asarray(traj["radius"])
    n = pos.shape[1]
    iu = np.triu_indices(n, 1)
    d = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=3)[:, iu[0], iu[1]]
    return int(np.count_nonzero(np.any(d < (r[:, None] + r[None])[iu], axis=1)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=positive_int, nargs="+", default=[8, 16],
                    help="sphere-swap sizes N (mjcbf run sphere --agents N) [8 16]")
    ap.add_argument("--seeds", type=positive_int, default=3,
                    help="seeds 0..N-1 per size [%(default)s]")
    ap.add_argument("--timing-seeds", type=positive_int, default=3,
                    help="seeds 0..N-1 of the sphere16 / circle16 timing runs [%(default)s]")
    args = ap.parse_args(argv)
    print("| N | seed | success | MuJoCo contacts | recomputed | QP failures | min h_c [m] "
          "| episode time [s] | us/agent-step |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in args.agents:
        for seed in range(args.seeds):
            src, ov = scene_source("sphere", n, [])
            res = mjcbf.run(load_scene(src, overrides=ov, seed=seed))
            m = res.metrics
            print(f"| {n} | {seed} | {m['success']} | {m['collisions']} | "
                  f"{recomputed_contacts(res.trajectory)} | {m['qp_failures']} | "
                  f"{m['min_h_c']:.4f} | {m['episode_time']} | "
                  f"{m['compute_us_per_agent_step']:.1f} |")
    sph, cir = [], []
    for seed in range(args.timing_seeds):
        for label, path, ov, out in (("sphere16", "sphere16.toml", [], sph),
                                     ("circle16", "circle12.toml", ["formation.agents=16"], cir)):
            m = mjcbf.run(load_scene(ROOT / "scenes" / path, overrides=ov, seed=seed)).metrics
            out.append(m["compute_us_per_agent_step"])
            print(f"timing {label} seed {seed}: {out[-1]:.1f} us/agent-step, "
                  f"success {m['success']}, episode {m['episode_time']}")
    ms, mc = statistics.median(sph), statistics.median(cir)
    print(f"median us/agent-step: sphere16 {ms:.1f}, circle16 {mc:.1f}, ratio {ms / mc:.2f}")
    return 0


if __name__ == "__main__":
    from _args import run_main

    run_main(main)
