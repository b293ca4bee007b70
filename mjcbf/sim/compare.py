"""Two saved runs side by side: are they the same run to the bit, and if not,
where do they part and what differs in how they were made?

Runs are deterministic on one machine: the same scene, seed and code give
the same ``trajectory.npz`` and ``metrics.json``. Another CPU, numpy's or
PIQP's vector code path, or another library version can round differently,
and a jammed scene amplifies a last-bit difference into another run
(docs/architecture.md). :func:`compare_runs` says which of these differ
between two run directories (``scene.json``'s scene, its and
``metrics.json``'s ``provenance`` with the machine's ``numerics``) beside
how far the trajectories part: the first recorded frame whose positions
differ in any bit, the first time the positions part by more than
1e-9 / 1e-6 / 1e-3 m, and the largest gap. ``mjcbf compare`` prints it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MjcbfError
from ..rundir import check_trajectory, read_trajectory

THRESHOLDS = (1e-9, 1e-6, 1e-3)
"""Position gaps [m] whose first crossing :class:`Divergence` reports."""

UNTIMED = ("wall_time_s", "controller_time_us", "controller_setup_s", "qp_time_us",
           "compute_us_per_agent_step", "versions", "provenance", "wall_time")
"""``metrics.json`` keys that differ between any two runs (timings, versions):
left out of the comparison, as ``scripts/digests.py`` leaves them out."""

HEADLINE = ("outcome", "success", "episode_time", "collisions", "obstacle_collisions",
            "qp_failures", "fallback_relaxed", "fallback_brake", "min_clearance", "min_h_c",
            "steps")
"""Metrics listed first when they differ."""


@dataclass(frozen=True)
class Divergence:
    """How far two runs' recorded positions part over their common frames.

    Attributes:
        frames: Recorded frames of each run.
        common: Frames compared (the shorter run's, where both recorded the
            same instants; 0 if they did not, see :attr:`why`).
        first_frame: First compared frame whose positions differ in any bit
            (``None``: none of them).
        first_time: Its time [s].
        beyond: ``{threshold [m]: first time [s] the largest gap over the
            agents exceeds it, or None}``, for :data:`THRESHOLDS`.
        max_gap: Largest distance [m] between one agent's two positions.
        max_agent, max_time: Where and when [s] it was (``None``: no gap).
        why: Why positions were not compared ("" if they were).
    """

    frames: tuple[int, int]
    common: int
    first_frame: int | None
    first_time: float | None
    beyond: dict[float, float | None]
    max_gap: float
    max_agent: int | None
    max_time: float | None
    why: str = ""


@dataclass(frozen=True)
class RunComparison:
    """:func:`compare_runs`'s answer.

    Attributes:
        a, b: The run directories.
        scene: Dotted keys of ``scene.json`` (provenance left out) that differ;
            ``None`` if a run has no ``scene.json``.
        arrays: Arrays of ``trajectory.npz`` that differ in any bit, or that
            only one run holds (``"name (only in A)"``).
        divergence: How far the positions part.
        metrics: ``{key: (a, b)}`` of the ``metrics.json`` values that
            differ, timings and versions left out (:data:`UNTIMED`).
        provenance: ``{dotted key: (a, b)}`` of ``metrics.json``'s
            provenance that differ (code, versions, platform, numerics).
    """

    a: Path
    b: Path
    scene: tuple[str, ...] | None
    arrays: tuple[str, ...]
    divergence: Divergence
    metrics: dict[str, tuple[Any, Any]]
    provenance: dict[str, tuple[Any, Any]]

    @property
    def same(self) -> bool:
        """The same run: every array and metric equal to the bit."""
        return not self.arrays and not self.metrics

    @property
    def made_alike(self) -> bool:
        """Same scene, code, versions and machine numerics (the platform
        string aside): then any difference is not rounding from elsewhere."""
        return self.scene == () and not any(
            k.split(".")[0] in ("mjcbf", "git_commit", "python", "packages", "numerics")
            for k in self.provenance)


def _flat(doc: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts as ``{dotted key: value}`` (lists and scalars as leaves)."""
    if not isinstance(doc, dict):
        return {prefix: doc}
    out: dict[str, Any] = {}
    for k, v in doc.items():
        out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _diff(a: dict, b: dict) -> dict[str, tuple[Any, Any]]:
    fa, fb = _flat(a), _flat(b)
    return {k: (fa.get(k), fb.get(k)) for k in sorted(fa.keys() | fb.keys())
            if k not in fa or k not in fb or fa[k] != fb[k]}


def _json(path: Path, what: str) -> dict | None:
    if not path.is_file():
        return None
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise MjcbfError(f"{what}: {path} cannot be read ({exc})")
    if not isinstance(doc, dict):
        raise MjcbfError(f"{what}: {path} must hold a JSON object")
    return doc


def _same_bits(x: np.ndarray, y: np.ndarray) -> bool:
    return x.shape == y.shape and x.dtype == y.dtype and (
        np.array_equal(x.view(np.uint8), y.view(np.uint8)) if x.dtype.kind == "f"
        else np.array_equal(x, y))


def divergence(t: np.ndarray, pa: np.ndarray, pb: np.ndarray, tb: np.ndarray | None = None
               ) -> Divergence:
    """How far positions ``pa`` (T_a, N, d) and ``pb`` (T_b, N, d), recorded at
    times ``t`` (T_a,) and ``tb`` (T_b,; default ``t``) [s], part."""
    tb = t if tb is None else tb
    frames = (len(pa), len(pb))
    none = dict.fromkeys(THRESHOLDS)
    m = min(frames)
    if pa.shape[1:] != pb.shape[1:]:
        return Divergence(frames, 0, None, None, none, float("nan"), None, None,
                          f"not comparable: positions {pa.shape[1:]} and {pb.shape[1:]} "
                          "(agents x dimensions)")
    if not _same_bits(np.ascontiguousarray(t[:m]), np.ascontiguousarray(tb[:m])):
        return Divergence(frames, 0, None, None, none, float("nan"), None, None,
                          "recorded at different instants (another timestep or [record] "
                          "every)")
    a, b = np.ascontiguousarray(pa[:m]), np.ascontiguousarray(pb[:m])
    bits = (a.view(np.uint64) != b.view(np.uint64)).reshape(m, -1).any(axis=1)
    if not bits.any():
        return Divergence(frames, m, None, None, none, 0.0, None, None)
    gap = np.linalg.norm(a - b, axis=2)              # (m, N) [m]
    worst = gap.max(axis=1)
    first = int(np.argmax(bits))
    beyond = {}
    for th in THRESHOLDS:
        over = np.nonzero(worst > th)[0]
        beyond[th] = float(t[over[0]]) if len(over) else None
    k, n = np.unravel_index(int(np.argmax(gap)), gap.shape)
    return Divergence(frames, m, first, float(t[first]), beyond, float(gap[k, n]), int(n),
                      float(t[k]))


def compare_runs(a: str | Path, b: str | Path) -> RunComparison:
    """Compare run directories ``a`` and ``b`` (written by :func:`mjcbf.write_run`).

    Raises:
        MjcbfError: One line naming the run (``RUN_A``/``RUN_B``) if one is not
            a run directory or its files cannot be read.
    """
    runs = []
    for label, d in (("RUN_A", Path(a)), ("RUN_B", Path(b))):
        try:
            arrays = read_trajectory(d, ("t", "pos"))
            check_trajectory(arrays, d / "trajectory.npz")
        except MjcbfError as exc:
            raise MjcbfError(str(exc).replace("RUN_DIR", label, 1)) from None
        runs.append((d, arrays, _json(d / "metrics.json", label) or {},
                     _json(d / "scene.json", label)))
    (da, ta, ma, sa), (db, tb, mb, sb) = runs
    scene = None
    if sa is not None and sb is not None:
        scene = tuple(_diff({k: v for k, v in sa.items() if k != "provenance"},
                            {k: v for k, v in sb.items() if k != "provenance"}))
    arrays = [k for k in sorted(ta.keys() & tb.keys())
              if not _same_bits(np.asarray(ta[k]), np.asarray(tb[k]))]
    arrays += [f"{k} (only in {'A' if k in ta else 'B'})" for k in sorted(ta.keys() ^ tb.keys())]
    div = divergence(np.asarray(ta["t"], float), np.asarray(ta["pos"], float),
                     np.asarray(tb["pos"], float), np.asarray(tb["t"], float))
    ka, kb = ({k: v for k, v in m.items() if k not in UNTIMED} for m in (ma, mb))
    metrics = {k: (ka.get(k), kb.get(k)) for k in sorted(ka.keys() | kb.keys())
               if ka.get(k) != kb.get(k)}
    order = {k: i for i, k in enumerate(HEADLINE)}
    metrics = dict(sorted(metrics.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))
    provenance = _diff(ma.get("provenance") or {}, mb.get("provenance") or {})
    return RunComparison(da, db, scene, tuple(arrays), div, metrics, provenance)


def _m(x: float) -> str:
    """``1e-09`` as ``1e-9``."""
    mant, _, exp = f"{x:.0e}".partition("e")
    return f"{mant}e{int(exp)}"


def _short(x: Any, width: int = 40) -> str:
    text = "none" if x is None else (f"{x:.6g}" if isinstance(x, float) else
                                    json.dumps(x, default=str) if isinstance(x, (dict, list))
                                    else str(x))
    return text if len(text) <= width else text[:width - 3] + "..."


def report(c: RunComparison, most: int = 8) -> str:
    """The comparison as text, one labelled line per part (``mjcbf compare``)."""
    d = c.divergence
    lines = [f"{c.a}  vs  {c.b}"]
    if c.scene is None:
        lines.append("  scene        not compared (a run has no scene.json)")
    else:
        lines.append("  scene        the same (scene.json, provenance aside)" if not c.scene
                     else f"  scene        differs in {len(c.scene)} "
                          + ("key: " if len(c.scene) == 1 else "keys: ")
                          + ", ".join(c.scene[:most]) + (" ..." if len(c.scene) > most else ""))
    if d.why:
        traj = d.why
    elif d.first_frame is None:
        traj = (f"positions the same to the bit over {d.common} frames"
                + (f" (recorded frames {d.frames[0]} / {d.frames[1]})"
                   if d.frames[0] != d.frames[1] else ""))
    else:
        parts = [f"differ from t = {d.first_time:.2f} s (frame {d.first_frame} of {d.common})"]
        parts += [f"part by > {_m(th)} m at t = {t:.2f} s" if t is not None
                  else f"never by > {_m(th)} m" for th, t in d.beyond.items()]
        parts.append(f"largest gap {d.max_gap:.3g} m (agent {d.max_agent}, t = {d.max_time:.2f} s)")
        traj = "; ".join(parts)
    lines.append(f"  trajectory   {traj}")
    if c.arrays and d.first_frame is None and not d.why:
        lines.append(f"               other arrays differ: {', '.join(c.arrays[:most])}")
    if c.metrics:
        items = [f"{k} {_short(x)} / {_short(y)}" for k, (x, y) in list(c.metrics.items())[:most]]
        more = len(c.metrics) - most
        lines.append(f"  metrics      {len(c.metrics)} differ: " + "; ".join(items)
                     + (f"; and {more} more" if more > 0 else ""))
    else:
        lines.append("  metrics      the same (timings and versions aside)")
    if c.provenance:
        items = [f"{k} {_short(x, 32)} / {_short(y, 32)}" for k, (x, y) in c.provenance.items()]
        lines.append("  made         differently: " + "; ".join(items[:most])
                     + (f"; and {len(items) - most} more" if len(items) > most else ""))
    else:
        lines.append("  made         alike (code, versions, platform, numerics)")
    if c.same:
        verdict = "the same run to the bit"
    elif c.made_alike:
        verdict = ("different runs of the same scene made alike: not a rounding difference "
                   "from another machine; a nondeterministic run is a bug (please report it)")
    elif c.scene:
        verdict = "different runs: the scenes differ"
    else:
        verdict = ("different runs of the same scene, made with other code, versions or "
                   "numerics: rounding-level differences are expected, and a jammed scene "
                   "amplifies them (docs/architecture.md)")
    lines.append(f"  verdict      {verdict}")
    return "\n".join(lines)
