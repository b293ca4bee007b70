"""Same-snapshot check of a controller change: the reference controller drives
the run, the candidate controller is evaluated on the identical state of a
second world at every step, and the largest input difference is reported.

A closed-loop comparison of two runs cannot show that a change is exact: the
circle scenes amplify differences at PIQP's tolerance (1e-9) to centimetres
within a few seconds. This script separates the per-step difference from that
amplification.

Usage::

    python scripts/replay_check.py OLD_CBFVO_PY scenes/circle12.toml [...]

``OLD_CBFVO_PY`` is one Python file defining ``CbfVoController``, imported
inside the installed ``mjcbf`` package: a revision's
``mjcbf/controllers/cbfvo.py`` from before 007493f, when the controller was
one module (e.g. ``git show bd6ef4c:mjcbf/controllers/cbfvo.py >
/tmp/cbfvo_old.py``). Since then the controller is the package
``mjcbf/controllers/cbfvo/``, which this command cannot load from another
revision; compare two settings of today's controller with
:func:`replay_worlds` (as ``scripts/solver_runs.py`` does for the solvers),
and two revisions with ``scripts/digests.py``.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _args import scene_file  # noqa: E402  (scripts/_args.py)

from mjcbf.controllers.cbfvo import CbfVoController
from mjcbf.scenefile import load_scene
from mjcbf.world import World


def load_reference(path: str):
    """``CbfVoController`` of the file ``path`` (exit 2 with one line if it has none)."""
    if not Path(path).is_file():
        sys.exit(f"replay_check.py: reference: no file {path}")
    spec = importlib.util.spec_from_file_location("mjcbf.controllers._reference_cbfvo", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    try:
        spec.loader.exec_module(mod)
    except Exception as exc:  # (a file of another layout fails in its imports)
        sys.exit(f"replay_check.py: reference: {path} does not import here "
                 f"({type(exc).__name__}: {exc}); see --help")
    if not hasattr(mod, "CbfVoController"):
        sys.exit(f"replay_check.py: reference: {path} defines no CbfVoController")
    return mod.CbfVoController


def replay(scene_path: str, Reference) -> dict:
    """:func:`replay_worlds` of the scene file with ``Reference`` driving and
    the installed :class:`CbfVoController` evaluated."""
    scene = load_scene(scene_path)
    return replay_worlds(scene, scene, Reference, CbfVoController)


def replay_worlds(scene_ref, scene_new, make_ref, make_new, steps: int | None = None) -> dict:
    """The controller ``make_ref(World(scene_ref))`` drives its world; the
    controller ``make_new(World(scene_new))`` is evaluated on the identical
    state of a second world at every step (the scenes differ in controller
    settings only, e.g. ``params.qp_solver``), for at most ``steps`` steps
    (default the scene's) or until every controlled agent is at its goal.

    Returns:
        ``steps``; ``max``, ``p99``, ``mean``: the largest, 99th-percentile
        and mean per-step ``max |ctrl_new - ctrl_ref|`` (ctrl units); ``over_1e-6``: steps
        above 1e-6; both controllers' QP failures; the new one's closed-form
        answers and agent-steps.
    """
    w_ref, w_new = World(scene_ref), World(scene_new)
    ref, new = make_ref(w_ref), make_new(w_new)
    diffs = []
    for _ in range(scene_ref.steps if steps is None else steps):
        mujoco.mj_step1(w_ref.model, w_ref.data)
        w_new.data.qpos[:] = w_ref.data.qpos
        w_new.data.qvel[:] = w_ref.data.qvel
        w_new.data.act[:] = w_ref.data.act   # (actuator states: the cars' speeds)
        w_new.data.time = w_ref.data.time
        mujoco.mj_forward(w_new.model, w_new.data)
        ref(w_ref.model, w_ref.data)
        new(w_new.model, w_new.data)
        diffs.append(float(np.max(np.abs(w_ref.data.ctrl - w_new.data.ctrl), initial=0.0)))
        mujoco.mj_step2(w_ref.model, w_ref.data)
        P = w_ref.read()[1]
        if np.all(w_ref.at_goal(P)[w_ref.controlled]):
            break
    d = np.array(diffs)
    return {"steps": len(d), "max": float(d.max()), "p99": float(np.percentile(d, 99)),
            "mean": float(d.mean()), "over_1e-6": int(np.sum(d > 1e-6)),
            "qp_failures": (ref.stats.qp_failures, new.stats.qp_failures),
            "closed_form": getattr(new, "closed_form_solves", 0),
            "qp_solves": new.stats.agent_steps}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reference", help="path of the reference cbfvo.py")
    ap.add_argument("scenes", nargs="+", type=scene_file, help="scene files to replay")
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
