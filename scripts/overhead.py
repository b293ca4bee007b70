"""Where a small scene's controller time goes, and what steps without Python would cost.

An experiment (the compiled loop of item 3 is not a mode of mjcbf): it
measures how much of the controller time of circle12 and the obstacle
scenes (exact solver) is the compiled step itself and how much is the
Python around it, and what the controller would cost if nothing but
compiled code ran between two ``mj_step`` calls.

For each scene, ``--repeats`` times interleaved (the median run by the
run loop's controller time is reported):

1. **The run loop** (as ``scripts/bench.py``'s: the controller, ``mj_step``,
   MuJoCo's contact judge, the goal test): the controller time per
   agent-step (its own timer), and of it the whole step's compiled call
   (:func:`mjcbf.controllers.cbfvo.kernel.step`, timed around the call);
   the rest is Python.
2. **mjcbf.run**, whose loop runs compiled stretches of steps where the
   run allows them (``mjcbf/sim/stretch.py``, the product's form of item 3).
3. **A compiled loop** from the same start: one ``numba.njit`` loop calls
   the same kernel and then ``mj_step`` through MuJoCo's C API (the function
   addresses and intrinsics of ``mjcbf/sim/stretch.py``, on
   ``MjModel._address`` / ``MjData._address``), with no Python between
   steps; the controller time is the kernel's, timed in the loop with
   ``clock_gettime``. A step that leaves an agent to Python (a failed QP
   and its fallback) is done by the controller as in the run loop, and
   its time is counted too. The loop runs no contact judge, no recorder
   and no statistics: its trajectory (``qpos`` after every step) is
   checked equal to the run loop's, to the bit, so its contacts are the
   run loop's.
4. **ORCA** (RVO2's ``do_step``, as ``scripts/bench.py`` runs it) on
   circle12 in the same process.

Ratios are per agent-step, to circle12's with the same loop, and to ORCA's.

Usage::

    python scripts/overhead.py [--scenes circle12 doorway corridor pillars] [--steps 600]
                               [--repeats 3] [--out results/overhead.md]

Linux only (the C library's ``clock_gettime`` and MuJoCo's ``libmujoco.so``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
from _args import positive_int, scene_stem  # noqa: E402  (scripts/_args.py)
from _provenance import code_version, cpu_model  # noqa: E402  (scripts/_provenance.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)


def _make_loop(kernel_step):
    """The experiment's loop: ``kernel_step`` and ``mj_step`` in one numba
    loop, through the C functions and intrinsics of ``mjcbf/sim/stretch.py``
    (no logs, no bookkeeping)."""
    import numba

    from mjcbf.sim import stretch

    fns = stretch._functions()
    if fns is None:
        sys.exit("overhead.py: needs Linux (libmujoco.so in the mujoco package, and libc)")
    mj_step, _, clock = fns
    call, now = stretch._call_pp, stretch._now

    @numba.njit
    def loop(start, n, maddr, daddr, qpos, qvel, X, ctrl, goals, prev, S, rest, qlog, secs, ts):
        """Steps ``start .. n-1`` until one leaves an agent to Python; returns
        ``(the step reached, the PD memory)``."""
        s = start
        while s < n:
            t0 = now(clock, ts)
            res, ref = kernel_step(True, True, qpos, qvel, X, ctrl, goals, prev, True, S,
                                   *rest)
            t1 = now(clock, ts)
            if res[5] < 0:   # (an agent left to Python: the controller does this step)
                return s, prev
            prev = ref[1]
            secs[s] = t1 - t0
            call(mj_step, maddr, daddr)
            qlog[s] = qpos
            s += 1
        return s, prev

    return loop


def run_loop(scene, steps: int, kernel_mod):
    """The run loop of ``scripts/bench.py`` (controller, ``mj_step``, contact
    judge, goal test), with the kernel's calls timed. Returns the figures and
    the ``qpos`` after every step (steps, nq)."""
    import mujoco

    from mjcbf.controllers import make_controller
    from mjcbf.sim.contacts import ContactMonitor
    from mjcbf.world import World

    world = World(scene)
    model, data = world.model, world.data
    ctrl = make_controller(scene.method, world)
    monitor = ContactMonitor(model, world.agent_geoms, world.obstacle_geoms)
    original = kernel_mod.step
    kernel_secs = []

    def timed(*args):
        t0 = time.perf_counter()
        out = original(*args)
        kernel_secs.append(time.perf_counter() - t0)
        return out

    qlog = []
    kernel_mod.step = timed
    try:
        for _ in range(min(steps, scene.steps)):
            ctrl(model, data)
            mujoco.mj_step(model, data)
            monitor.update(data)
            qlog.append(data.qpos.copy())
            if np.all(world.at_goal(world.read(data)[1])[world.controlled]):
                break
    finally:
        kernel_mod.step = original
    st = ctrl.stats
    n = ctrl.n_controlled
    if ctrl._whole is None or len(kernel_secs) < st.steps:
        sys.exit(f"overhead.py: {scene.name}: the controller did not take the whole step "
                 "every step (a scene with one group of double integrators is needed)")
    ctrl_s = float(np.sum(st.step_seconds))
    kern_s = float(np.sum(kernel_secs[-st.steps:]))
    return {"steps": st.steps, "agents": n, "ctrl": ctrl_s / st.agent_steps * 1e6,
            "kernel": kern_s / st.agent_steps * 1e6,
            "python": (ctrl_s - kern_s) / st.agent_steps * 1e6,
            "collisions": monitor.report.collisions + monitor.report.obstacle_collisions,
            "failures": st.qp_failures}, np.array(qlog)


def compiled_loop(scene, steps: int, loop) -> tuple[dict, np.ndarray]:
    """The same steps with :func:`_make_loop`'s loop; the first step (PD
    memory unset) and the steps that leave an agent to Python are the
    controller's own."""
    import mujoco

    from mjcbf.controllers import make_controller
    from mjcbf.world import World

    world = World(scene)
    model, data = world.model, world.data
    ctrl = make_controller(scene.method, world)
    wp = ctrl._whole
    veh = wp.vehicle
    goals = ctrl.goal[wp.plan.span]
    qlog = np.zeros((steps, model.nq))
    secs = np.zeros(steps)
    ts = np.zeros(2, dtype=np.int64)
    by_python = 0
    s = 0
    while s < steps:
        if s > 0 and veh.pd_memory is not None:
            s, prev = loop(s, steps, model._address, data._address, data.qpos, data.qvel, wp.X,
                           data.ctrl, goals, veh.pd_memory, wp.S, tuple(wp.rest), qlog, secs,
                           ts)
            veh.pd_memory = prev
            if s == steps:
                break
        ctrl(model, data)
        secs[s] = ctrl.stats.step_seconds[-1]
        by_python += 1
        mujoco.mj_step(model, data)
        qlog[s] = data.qpos
        s += 1
    n = ctrl.n_controlled
    return {"ctrl": float(secs.sum()) / (steps * n) * 1e6, "by_python": by_python}, qlog


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="+", type=scene_stem,
                    default=["circle12", "doorway", "corridor", "pillars"],
                    help="stems of scenes/*.toml (circle12, the baseline, always runs) "
                         "[circle12 doorway corridor pillars]")
    ap.add_argument("--steps", type=positive_int, default=600,
                    help="control steps per run (fewer if all agents arrive first)")
    ap.add_argument("--repeats", type=positive_int, default=3,
                    help="runs per scene, interleaved; the median run is reported [%(default)s]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "overhead.md",
                    help="the report to write [results/overhead.md]")
    add_overwrite(ap)
    args = ap.parse_args()
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    if args.repeats < 1 or args.steps < 2:
        sys.exit("overhead.py: --repeats must be >= 1 and --steps >= 2")
    import bench   # (scripts/bench.py: the scenes and ORCA's run)

    from mjcbf.controllers.cbfvo import kernel

    loop = _make_loop(kernel.step)
    scenes = ["circle12"] + [s for s in args.scenes if s != "circle12"]
    runs: dict[str, list[dict]] = {s: [] for s in scenes}
    orca = []
    for rep in range(args.repeats):
        for name in scenes:
            scene = bench.named_scene(name, "exact")
            r, q_run = run_loop(scene, args.steps, kernel)
            c, q_c = compiled_loop(scene, r["steps"], loop)
            r.update(compiled=c["ctrl"], by_python=c["by_python"],
                     same=bool(np.array_equal(q_run, q_c)),
                     stretched=bench.run_stretched(scene, args.steps)["ctrl_mean"])
            runs[name].append(r)
            print(f"[{rep + 1}/{args.repeats}] {name}: run loop {r['ctrl']:.2f} us/agent-step "
                  f"(kernel {r['kernel']:.2f}), compiled loop {r['compiled']:.2f}, "
                  f"trajectory equal: {r['same']}", file=sys.stderr, flush=True)
        orca.append(bench.run_orca(bench.named_scene("circle12", "exact"), args.steps))
    rows = []
    for name in scenes:
        rs = sorted(runs[name], key=lambda x: x["ctrl"])
        rows.append({**rs[len(rs) // 2], "scene": name, "all_same": all(x["same"] for x in rs),
                     "each": [x["ctrl"] for x in runs[name]],
                     "each_c": [x["compiled"] for x in runs[name]]})
    orca_us = sorted(o["step_us"] for o in orca)[len(orca) // 2]
    write_md(args, rows, orca_us, orca)


def write_md(args, rows, orca_us: float, orca: list[dict]) -> None:
    base = rows[0]
    lines = [
        "# Where a small scene's controller time goes",
        "",
        f"Command: `python scripts/overhead.py --scenes {' '.join(r['scene'] for r in rows)} "
        f"--steps {args.steps} --repeats {args.repeats}` ({code_version()}).",
        f"CPU: {cpu_model()} ({os.cpu_count()} logical cores). Exact solver "
        "(`params.qp_solver = \"exact\"`); each scene run "
        f"{args.repeats} times interleaved, the median run by its run-loop controller time.",
        "",
        "*Run loop*: `scripts/bench.py`'s loop (controller, `mj_step`, MuJoCo's contact judge, "
        "goal test); the controller's own timer, and of it the compiled whole step "
        "(`kernel.step`, timed around its call); the rest is Python. *Compiled loop*: the same "
        "kernel and `mj_step` (MuJoCo's C API through ctypes) in one numba loop, nothing in "
        "Python between steps (an experiment, not a mode of mjcbf: no contact judge, recorder "
        "or statistics run in it); steps that leave an agent to Python are the controller's, "
        "as in the run loop, and their time counts. \"Trajectory equal\": `qpos` after every "
        "step equals the run loop's to the bit, in every run. *mjcbf.run, stretches*: the "
        "product's run loop, which runs compiled stretches of steps where the run allows "
        "them (`mjcbf/sim/stretch.py`: the same kernel and `mj_step` in one call per stretch, "
        "then the contact judge, recorder and statistics of each step from its logs). All "
        "times in us per agent-step.",
        "",
        "| scene | agents | steps | run loop: controller | of it the kernel call | of it Python "
        "| / circle12 (run loop) | mjcbf.run, stretches: controller | / circle12 (stretches) "
        "| compiled loop: controller | / circle12 (compiled loop) "
        "| steps by the controller "
        "(compiled loop) | trajectory equal | contacts | QP fail | run loop, each run "
        "| compiled loop, each run |",
        "|" + "---|" * 17,
    ]
    for r in rows:
        lines.append(
            f"| {r['scene']} | {r['agents']} | {r['steps']} | {r['ctrl']:.2f} | "
            f"{r['kernel']:.2f} | {r['python']:.2f} | {r['ctrl'] / base['ctrl']:.2f} | "
            f"{r['stretched']:.2f} | {r['stretched'] / base['stretched']:.2f} | "
            f"{r['compiled']:.2f} | {r['compiled'] / base['compiled']:.2f} | {r['by_python']} | "
            f"{r['all_same']} | {r['collisions']} | {r['failures']} | "
            f"{' / '.join(f'{x:.2f}' for x in r['each'])} | "
            f"{' / '.join(f'{x:.2f}' for x in r['each_c'])} |")
    each = " / ".join(f"{o['step_us']:.2f}" for o in orca)
    lines += [
        "",
        f"ORCA (`do_step`, circle12, same process, median of {len(orca)}): {orca_us:.2f} us per "
        f"agent-step (each run: {each}). circle12's "
        f"controller / ORCA: run loop {base['ctrl'] / orca_us:.2f}x, mjcbf.run with stretches "
        f"{base['stretched'] / orca_us:.2f}x, compiled loop {base['compiled'] / orca_us:.2f}x.",
    ]
    write_atomic(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}", file=sys.stderr)


if __name__ == "__main__":
    main()
