"""Trajectory figures of saved runs (the paper's Fig. 3 style), with matplotlib.

``mjcbf plot RUN_DIR [RUN_DIR ...] --out FIG.png`` draws one panel per run
directory: each agent's path in its video colour (:func:`mjcbf.world.agent_color`,
passive agents dark grey) with arrowheads in the direction of motion, its
start (a circle of its true radius) and goal (a cross), static obstacles in
grey, MuJoCo contacts as red dots, equal aspect and a scale bar in the bottom
left. Panels fill a grid of ``--cols`` columns row by row, so a methods x N
grid like Fig. 3 is one call::

    mjcbf plot runs/circle4-cbfvo-s0 runs/circle8-cbfvo-s0 \\
               runs/circle4-orca-s0  runs/circle8-orca-s0 --cols 2 --out fig3.png

A run in space (``pos`` (T, N, 3): sphere agents, quadrotors) gets a panel
on matplotlib's 3-D axes instead (:mod:`mjcbf.viz.plot3d`); planar and 3-D
runs may share one figure.

Only pyplot-free matplotlib (``Figure`` + Agg) is used: no global state, no display.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import MjcbfError
from ..rundir import check_output_file, check_trajectory, publish, read_trajectory

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


@dataclass
class RunData:
    """What a panel shows of one run directory.

    Attributes:
        path: The run directory.
        t: Recorded times (T,), in [s].
        pos: Positions (T, N, d), in [m] (``d`` = 2, or 3 for a run in space).
        radius: True radii (N,), in [m].
        goal: Goals (N, d), in [m].
        passive: Passive mask (N,).
        contact: Agents in MuJoCo contact (T, N) bool (all False if not saved).
        obstacles: The scene's obstacles (``ObstacleSpec``), empty without scene.json.
        metrics: ``metrics.json`` (empty dict if absent).
    """

    path: Path
    t: np.ndarray
    pos: np.ndarray
    radius: np.ndarray
    goal: np.ndarray
    passive: np.ndarray
    contact: np.ndarray
    obstacles: tuple
    metrics: dict[str, Any]

    @property
    def dim(self) -> int:
        """Dimension of the positions: 2 (planar) or 3 (in space)."""
        return int(self.pos.shape[2])


def load_run(run_dir: str | Path) -> RunData:
    """Read a run directory; a one-line :class:`MjcbfError` if it has no usable trajectory."""
    d = Path(run_dir)
    traj = d / "trajectory.npz"
    arr = read_trajectory(d, ("t", "pos", "radius", "goal"))
    check_trajectory(arr, traj)
    pos = np.asarray(arr["pos"], dtype=float)
    goal = np.asarray(arr["goal"], float)
    n = pos.shape[1]
    contact = np.asarray(arr.get("contact", np.zeros(pos.shape[:2], dtype=bool)), dtype=bool)
    passive = np.asarray(arr.get("passive", np.zeros(n, dtype=bool)), dtype=bool)
    obstacles: tuple = ()
    if (d / "scene.json").is_file():
        from ..scenefile import load_scene

        try:
            obstacles = load_scene(d / "scene.json").obstacles
        except MjcbfError as exc:
            raise MjcbfError(f"RUN_DIR: {exc}" if str(exc).startswith(str(d / "scene.json"))
                             else f"RUN_DIR: {d / 'scene.json'}: {exc}")
    metrics: dict[str, Any] = {}
    if (d / "metrics.json").is_file():
        try:
            metrics = json.loads((d / "metrics.json").read_text())
        except (OSError, ValueError) as exc:
            raise MjcbfError(f"RUN_DIR: {d / 'metrics.json'} cannot be read ({exc})")
        if not isinstance(metrics, dict):
            raise MjcbfError(f"RUN_DIR: {d / 'metrics.json'} must hold a JSON object")
    return RunData(d, np.asarray(arr["t"], dtype=float), pos, np.asarray(arr["radius"], float),
                   goal, passive, contact, obstacles, metrics)


def check_figure_path(path: str | Path, *, overwrite: bool = False) -> Path:
    """Fail before drawing if a figure cannot be written at ``path``; an
    existing file there is replaced only with ``overwrite``."""
    return check_output_file(path, "--out", FIGURE_SUFFIXES, overwrite=overwrite)


def panel_title(run: RunData) -> str:
    """``"<method>, N=<agents>"`` and the contact count when metrics.json has them."""
    m = run.metrics
    parts = [str(m.get("method", run.path.name)), f"N={run.pos.shape[1]}"]
    if "collisions" in m:
        parts.append(f"{m['collisions']} collisions")
    return ", ".join(parts)


def nice_length(span: float) -> float:
    """A round scale-bar length (1, 2 or 5 x 10^k) of about a fifth of ``span`` [m]."""
    target = max(span / 5.0, 1e-9)
    k = math.floor(math.log10(target))
    for m in (5.0, 2.0, 1.0):
        if m * 10**k <= target:
            return m * 10**k
    return 10**k  # pragma: no cover


def draw_run(ax, run: RunData, *, arrows: int = 6, title: str | None = None) -> None:
    """Draw one run into a matplotlib ``Axes`` (a 3-D run: into an ``Axes3D``,
    made with ``projection="3d"``, by :func:`mjcbf.viz.plot3d.draw_run_3d`)."""
    if run.dim == 3:
        from .plot3d import draw_run_3d

        draw_run_3d(ax, run, arrows=arrows, title=panel_title(run) if title is None else title)
        return
    from matplotlib.patches import Circle, Polygon
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    from ..shapes import SHAPES
    from ..world import OBSTACLE_RGBA, PASSIVE_RGBA, agent_color

    n = run.pos.shape[1]
    for o in run.obstacles:
        ax.add_patch(Polygon(SHAPES.get(o.shape)().outline(o), closed=True, color=OBSTACLE_RGBA))
    for i in range(n):
        color = PASSIVE_RGBA if run.passive[i] else agent_color(i, n)
        p = run.pos[:, i]
        ok = np.all(np.isfinite(p), axis=1)
        p = p[ok]
        if len(p) == 0:
            continue
        ax.add_patch(Circle(tuple(p[0]), run.radius[i], fill=False, lw=0.8, ec=color, alpha=0.7))
        ax.plot(p[:, 0], p[:, 1], "-", color=color, lw=1.4, solid_capstyle="round")
        if not run.passive[i]:
            ax.plot(*run.goal[i], marker="x", ms=6, mew=1.5, color=color, ls="none")
        _path_arrows(ax, p, color, arrows)
        hit = run.contact[:, i][ok] if run.contact.shape[1] == n else np.zeros(len(p), bool)
        if np.any(hit):
            ax.plot(p[hit, 0], p[hit, 1], "o", ms=3, color=(0.95, 0.05, 0.05), ls="none",
                    zorder=5)
    lo, hi = _extent(run)
    margin = 0.05 * float(max(hi - lo))
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xticks([])
    ax.set_yticks([])
    length = nice_length(float(max(hi - lo)))
    ax.add_artist(AnchoredSizeBar(ax.transData, length, f"{length:g} m", "lower left",
                                  pad=0.4, borderpad=0.3, sep=3, frameon=False,
                                  size_vertical=0.0))
    ax.set_title(panel_title(run) if title is None else title, fontsize=9)


def _path_arrows(ax, p: np.ndarray, color, count: int) -> None:
    """Arrowheads at ``count`` points evenly spaced by arc length, along the motion."""
    if count <= 0 or len(p) < 2:
        return
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 1e-9:
        return
    for frac in (np.arange(count) + 0.5) / count:
        k = int(np.searchsorted(s, frac * s[-1]))
        k = min(max(k, 1), len(p) - 1)
        a, b = p[k - 1], p[k]
        if np.linalg.norm(b - a) <= 1e-12:
            continue
        ax.annotate("", xy=tuple(b), xytext=tuple(a),
                    arrowprops=dict(arrowstyle="-|>", color=color, lw=0, mutation_scale=11,
                                    shrinkA=0, shrinkB=0))


def _extent(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    pts = run.pos.reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    r = float(run.radius.max()) if run.radius.size else 0.0
    lo = np.minimum(pts.min(axis=0), run.goal.min(axis=0)) - r
    hi = np.maximum(pts.max(axis=0), run.goal.max(axis=0)) + r
    for o in run.obstacles:
        c, b = np.asarray(o.position), o.bounding_radius
        lo, hi = np.minimum(lo, c - b), np.maximum(hi, c + b)
    return lo, hi


def plot_runs(run_dirs: Sequence[str | Path], out: str | Path, *, cols: int | None = None,
              panel_size: float = 3.2, dpi: int = 150, arrows: int = 6,
              titles: Sequence[str] | None = None, overwrite: bool = False) -> Path:
    """One panel per run directory, ``cols`` per row, saved atomically to ``out``.

    Args:
        run_dirs: Run directories (``trajectory.npz``, optional ``scene.json``
            and ``metrics.json``).
        out: Figure path (.png, .pdf or .svg).
        cols: Panels per row (default: all in one row up to 4).
        panel_size: Panel width and height, in [inch].
        dpi: Resolution of raster output.
        arrows: Arrowheads per path.
        titles: Panel titles (default method, N and collisions).
        overwrite: Replace an existing file at ``out``.

    Returns:
        ``out``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = check_figure_path(out, overwrite=overwrite)
    if not run_dirs:
        raise MjcbfError("RUN_DIR: give at least one run directory")
    if titles is not None and len(titles) != len(run_dirs):
        raise MjcbfError(f"titles: {len(titles)} titles for {len(run_dirs)} runs")
    if cols is not None and cols < 1:
        raise MjcbfError(f"--cols: must be >= 1, got {cols}")
    if dpi < 10 or dpi > 1200:
        raise MjcbfError(f"--dpi: must be in [10, 1200], got {dpi}")
    runs = [load_run(d) for d in run_dirs]  # all checked before drawing anything
    k = len(runs)
    cols = min(k, 4 if cols is None else cols)
    rows = math.ceil(k / cols)
    fig = Figure(figsize=(panel_size * cols, panel_size * rows), layout="constrained")
    FigureCanvasAgg(fig)
    if all(r.dim == 2 for r in runs):
        axes = list(fig.subplots(rows, cols, squeeze=False).ravel())
    else:  # a run in space needs 3-D axes; each panel gets the projection it needs
        axes = [fig.add_subplot(rows, cols, j + 1,
                                projection="3d" if j < k and runs[j].dim == 3 else None)
                for j in range(rows * cols)]
    for j, ax in enumerate(axes):
        if j < k:
            draw_run(ax, runs[j], arrows=arrows, title=None if titles is None else titles[j])
        else:
            ax.set_axis_off()
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=out.suffix,
                               dir=out.resolve().parent)
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi)
        check_figure_path(out, overwrite=overwrite)  # nothing appeared there meanwhile
        publish(tmp, out)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return out


__all__ = ["RunData", "load_run", "draw_run", "plot_runs", "check_figure_path", "nice_length",
           "panel_title"]
