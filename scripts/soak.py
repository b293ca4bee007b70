"""Soak test: many seeded random scenes with CBF-VO, every contact accounted for.

Runs ``--runs`` random scenes (seed k for run k): 2-20 controlled agents with
mixed radii, static discs in some, passive (constant-velocity) agents in about
a third. Writes ``results/soak.md``: runs, crashes, MuJoCo contacts, QP
failures, fallback steps, worst min clearance and barrier audit, split into
cooperative runs (no passive agents) and runs with passive agents. Each
contact of a passive run is explained by the documented limit
(docs/safety.md) or marked UNEXPLAINED.

Usage::

    python scripts/soak.py                 # 200 runs, 2 worker processes
    python scripts/soak.py --runs 20 --out /tmp/soak.md
"""

from __future__ import annotations

import argparse
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from _args import command_line, positive_int  # noqa: E402  (scripts/_args.py)
from _provenance import code_version  # noqa: E402  (scripts/_provenance.py)
from _output import add_overwrite, check_outputs, write_atomic  # noqa: E402  (scripts/_output.py)

ROOT = Path(__file__).resolve().parents[1]
"""Code version of the run, set by main() when it starts."""
FALLBACK_WINDOW = 2.0
"""A QP failure this long (in [s]) before a contact counts as its cause."""


def scene_for(seed: int) -> dict:
    """The soak scene of one seed (all choices from the seed)."""
    from mjcbf.formations.random import random_scene_document

    rng = np.random.default_rng([seed, 50_4_4])
    n = int(rng.integers(2, 21))
    passive = int(rng.integers(1, 4)) if rng.random() < 1.0 / 3.0 else 0
    obstacles = int(rng.integers(1, 4)) if rng.random() < 0.3 else 0
    lo = float(rng.uniform(0.2, 0.4))
    hi = float(rng.uniform(lo, 0.8))
    return random_scene_document(seed, n, passive=passive, obstacles=obstacles,
                                 radius_range=(lo, hi), passive_speed=(0.3, 1.5),
                                 duration=60.0, name=f"soak{seed}")


def h_brake_start(doc: dict, i: int, j: int, inflation: float, u_max: float) -> float:
    """Braking barrier h_c of agent i w.r.t. agent j at t = 0 (inflated radii), in [m]."""
    a, b = doc["agents"][i], doc["agents"][j]
    p = np.subtract(b["position"], a["position"])
    v = np.subtract(b["velocity"], a["velocity"])
    d = float(np.linalg.norm(p))
    nu = min(0.0, float(v @ p) / d)
    return d - (1.0 + inflation) * (a["radius"] + b["radius"]) - nu * nu / (2.0 * u_max)


def explain(doc: dict, event: tuple[float, int, int], fail_times: np.ndarray,
            params: dict) -> str:
    """Why a contact happened, in terms of the documented limit (docs/safety.md)."""
    t, a, b = event
    agents = doc["agents"]
    passive = [bool(x["passive"]) for x in agents]
    if b < 0:
        if passive[a]:
            return "passive agent hit a static disc (no controller involved)"
        kind = "controlled agent hit a static disc"
    elif passive[a] and passive[b]:
        return "two passive agents (no controller involved)"
    else:
        i, j = (b, a) if passive[a] else (a, b)
        if passive[j]:
            hc0 = h_brake_start(doc, i, j, params["inflation"], params["u_max"])
            speed = float(np.linalg.norm(agents[j]["velocity"]))
            if hc0 < 0:
                return (f"L1: passive agent started inside the braking distance "
                        f"(h_c(0) = {hc0:.2f} m)")
            if speed > params["v_max"]:
                return f"L2: passive agent faster ({speed:.2f} m/s) than v_max"
            kind = "controlled agent hit by a passive agent"
        else:
            kind = "two controlled agents"
    recent = fail_times[(fail_times <= t + 1e-9) & (fail_times >= t - FALLBACK_WINDOW)]
    if recent.size:
        return (f"L3: {kind} after {recent.size} QP failure step(s) in the "
                f"{FALLBACK_WINDOW:g} s before (no admissible input: hard rows of several "
                f"objects conflict; the fallback relaxes them)")
    return f"UNEXPLAINED: {kind}"


def run_one(seed: int, sets: tuple[str, ...] = ()) -> dict:
    """Run one soak scene (``sets``: ``--set`` overrides); never raises (a
    crash is recorded)."""
    import mjcbf  # noqa: F401  (registers everything)
    from mjcbf.scenefile import load_scene
    from mjcbf.sim import run

    doc = scene_for(seed)
    n = sum(not a["passive"] for a in doc["agents"])
    out = {"seed": seed, "agents": n, "passive": len(doc["agents"]) - n,
           "obstacles": len(doc["obstacles"]), "crash": None}
    fail_times: list[float] = []
    last = [0]

    def on_step(world, data, step, snapshot):
        # A step whose controller call saw a new QP failure (time of the command).
        f = result_stats[0].qp_failures if result_stats else 0
        if f > last[0]:
            fail_times.append(float(data.time) - world.scene.timestep)
            last[0] = f

    result_stats: list = []
    t0 = time.perf_counter()
    try:
        scene = load_scene(doc, overrides=list(sets))
        # run() makes the controller; wrap the factory to read its stats per step.
        import mjcbf.sim.loop as sim

        orig = sim.make_controller

        def capture(name, world):
            c = orig(name, world)
            result_stats.append(c.stats)
            return c

        sim.make_controller = capture
        try:
            res = run(scene, on_step=on_step)
        finally:
            sim.make_controller = orig
        m = res.metrics
        out.update({k: m[k] for k in ("collisions", "obstacle_collisions", "qp_failures",
                                      "fallback_relaxed", "fallback_brake", "min_clearance",
                                      "min_obstacle_clearance", "min_h_c",
                                      "negative_h_c_steps", "success", "hard_row_violations")})
        params = {k: getattr(scene.params, k) for k in ("inflation", "u_max", "v_max")}
        out["explanations"] = [explain(doc, tuple(e), np.array(fail_times), params)
                               for e in m["contact_events"]]
    except Exception as exc:  # a crash is a finding, not a reason to stop the soak
        out["crash"] = f"{exc.__class__.__name__}: {exc}"
        out["traceback"] = traceback.format_exc()
    out["wall_s"] = time.perf_counter() - t0
    return out


def _fmt(x, nd=3) -> str:
    return "n/a" if x is None else f"{x:.{nd}f}"


def summarise(rows: list[dict], command: str, wall: float) -> str:
    ok = [r for r in rows if r["crash"] is None]
    coop = [r for r in ok if r["passive"] == 0]
    pas = [r for r in ok if r["passive"] > 0]

    def block(rs: list[dict]) -> dict:
        def tot(k):
            return int(sum(r[k] for r in rs))
        mins = [r["min_clearance"] for r in rs if r["min_clearance"] is not None]
        omins = [r["min_obstacle_clearance"] for r in rs
                 if r["min_obstacle_clearance"] is not None]
        hcs = [r["min_h_c"] for r in rs if r["min_h_c"] is not None]
        return {"runs": len(rs), "contacts": tot("collisions") + tot("obstacle_collisions"),
                "runs_with_contact": sum(1 for r in rs
                                         if r["collisions"] + r["obstacle_collisions"]),
                "qp_failures": tot("qp_failures"), "relaxed": tot("fallback_relaxed"),
                "brake": tot("fallback_brake"),
                "runs_with_qp_failure": sum(1 for r in rs if r["qp_failures"]),
                "min_clear": min(mins) if mins else None,
                "min_oclear": min(omins) if omins else None,
                "min_hc": min(hcs) if hcs else None,
                "neg_hc_runs": sum(1 for r in rs if r["negative_h_c_steps"]),
                "success": sum(1 for r in rs if r["success"]),
                "hard_viol": tot("hard_row_violations")}

    lines = [f"# Soak: {len(rows)} seeded random scenes with CBF-VO", "",
             f"Command: `{command}`", "",
             f"Measured on this 2-core machine; wall time {wall:.0f} s. Code: "
             f"{code_version()}.", "",
             "Scenes: `scripts/soak.py:scene_for(seed)`, seed 0..N-1: 2-20 controlled agents, "
             "radii uniform in a random [lo, hi] within [0.2, 0.8] m, static discs in ~30 %, "
             "1-3 passive agents (0.3-1.5 m/s, aimed through the region) in ~1/3, 60 s, "
             "dt 0.05 s, default parameters. Contacts are MuJoCo contacts on the true "
             "geometry (ContactMonitor).", "",
             f"**Crashes: {len(rows) - len(ok)}**", "",
             "| runs | count | contacts (runs) | QP failures (runs) | relaxed / brake fallback "
             "steps | hard-row violations | worst min clearance agents / discs [m] | "
             "min h_c [m] (runs < 0) | reached goals |",
             "|---|---|---|---|---|---|---|---|---|"]
    for label, rs in (("cooperative (no passive agents)", coop), ("with passive agents", pas),
                      ("all", ok)):
        b = block(rs)
        lines.append(f"| {label} | {b['runs']} | {b['contacts']} ({b['runs_with_contact']}) | "
                     f"{b['qp_failures']} ({b['runs_with_qp_failure']}) | {b['relaxed']} / "
                     f"{b['brake']} | {b['hard_viol']} | {_fmt(b['min_clear'])} / "
                     f"{_fmt(b['min_oclear'])} | {_fmt(b['min_hc'], 4)} ({b['neg_hc_runs']}) | "
                     f"{b['success']} |")
    lines += ["", "## Contacts and their explanation", ""]
    events = [(r, e) for r in ok for e in r.get("explanations", [])]
    if not events:
        lines.append("None.")
    else:
        lines += ["| seed | agents | passive | explanation |", "|---|---|---|---|"]
        for r, e in events:
            lines.append(f"| {r['seed']} | {r['agents']} | {r['passive']} | {e} |")
        unexplained = sum(1 for _, e in events if e.startswith("UNEXPLAINED"))
        lines += ["", f"Unexplained contacts: **{unexplained}**."]
    crashes = [r for r in rows if r["crash"] is not None]
    if crashes:
        lines += ["", "## Crashes", ""]
        for r in crashes:
            lines += [f"- seed {r['seed']}: {r['crash']}", "", "```", r["traceback"], "```"]
    lines += ["", "Labels: L1 = the passive agent started inside the CBF-VO agent's braking "
              "distance (h_c(0) < 0); L2 = it moves faster than v_max, so the agent cannot "
              "out-run it; L3 = the agent's QP had no solution (hard rows of several objects "
              "conflict) shortly before, so the fallback relaxed the braking rows. See "
              "docs/safety.md.", ""]
    return "\n".join(lines)



def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=positive_int, default=200,
                    help="random scenes to run, seeds 0..N-1 [%(default)s]")
    ap.add_argument("--workers", type=positive_int, default=2,
                    help="worker processes [%(default)s]")
    ap.add_argument("--out", type=Path, default=ROOT / "results" / "soak.md",
                    help="the report to write [results/soak.md]")
    add_overwrite(ap)
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="scene override for every run (repeatable), e.g. "
                         "params.joint_conflicts=false")
    args = ap.parse_args(argv)
    check_outputs({"--out": args.out}, overwrite=args.overwrite)
    command = command_line(__file__, argv)
    from mjcbf.experiments import run_tasks

    t0 = time.perf_counter()
    seeds = list(range(args.runs))
    rows = run_tasks(run_one, [(s, tuple(args.sets)) for s in seeds], workers=max(1, args.workers),
                     progress=True, name="soak", labels=[f"seed {s}" for s in seeds])
    text = summarise(rows, command, time.perf_counter() - t0)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(args.out, text)
    print(text)
    return 0 if all(r["crash"] is None for r in rows) else 1


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit("soak.py: interrupted")
