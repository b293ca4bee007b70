"""Same-snapshot check of a controller change: the reference controller drives
the run, the candidate controller is evaluated on the identical state of a
second world at every step, and the largest input difference is reported.

A closed-loop comparison of two runs cannot show that a change is exact: the
circle scenes amplify differences at PIQP's tolerance (1e-9) to centimetres
within a few seconds. This script separates the per-step difference from that
amplification.

Usage::

    python scripts/replay_check.py OLD_CBFVO_PY scenes/circle12.toml [...]

``OLD_CBFVO_PY`` is the reference version of ``mjcbf/controllers/cbfvo.py``
(e.g. ``git show bd6ef4c:mjcbf/controllers/cbfvo.py > /tmp/cbfvo_old.py``);
it is imported inside the installed ``mjcbf`` package.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys

import mujoco
import numpy as np

from mjcbf.controllers.cbfvo import CbfVoController
from mjcbf.scenefile import load_scene
from mjcbf.world import World


def load_reference(path: str):
    spec = importlib.util.spec_from_file_location("mjcbf.controllers._reference_cbfvo", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod.CbfVoController


def replay(scene_path: str, Reference) -> dict:
    scene = load_scene(scene_path)
    w_ref, w_new = World(scene), World(scene)
    ref, new = Reference(w_ref), CbfVoController(w_new)
    diffs = []
    for _ in range(scene.steps):
        mujoco.mj_step1(w_ref.model, w_ref.data)
        w_new.data.qpos[:] = w_ref.data.qpos
        w_new.data.qvel[:] = w_ref.data.qvel
        w_new.data.time = w_ref.data.time
        mujoco.mj_forward(w_new.model, w_new.data)
        ref(w_ref.model, w_ref.data)
        new(w_new.model, w_new.data)
        diffs.append(float(np.max(np.abs(w_ref.data.ctrl - w_new.data.ctrl))))
        mujoco.mj_step2(w_ref.model, w_ref.data)
        P = w_ref.read()[1]
        if np.all(w_ref.at_goal(P)[w_ref.controlled]):
            break
    d = np.array(diffs)
    return {"steps": len(d), "max": float(d.max()), "p99": float(np.percentile(d, 99)),
            "over_1e-6": int(np.sum(d > 1e-6)),
            "qp_failures": (ref.stats.qp_failures, new.stats.qp_failures),
            "closed_form": new.closed_form_solves, "qp_solves": new.stats.agent_steps}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reference", help="path of the reference cbfvo.py")
    ap.add_argument("scenes", nargs="+")
    args = ap.parse_args()
    Reference = load_reference(args.reference)
    for s in args.scenes:
        r = replay(s, Reference)
        print(f"{s}: {r['steps']} steps, max |du| {r['max']:.2e}, p99 {r['p99']:.2e}, "
              f"steps with |du| > 1e-6: {r['over_1e-6']}, QP failures ref/new "
              f"{r['qp_failures'][0]}/{r['qp_failures'][1]}, closed-form "
              f"{r['closed_form']} of {r['qp_solves']}")


if __name__ == "__main__":
    main()
