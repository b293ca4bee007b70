"""Trajectory panels of 3-D runs (``pos`` (T, N, 3)), on matplotlib's 3-D axes.

:func:`mjcbf.viz.plot.plot_runs` draws a run whose ``trajectory.npz`` holds
positions in space with :func:`draw_run_3d`: each agent's path in its video
colour (passive agents dark grey) with a few arrowheads along the motion,
its faint shadow on the floor plane of the panel, its start (a hollow
circle) and goal (a cross), the static obstacles in translucent grey
(spheres, boxes and capsules drawn as meshes, any other shape as the
wireframe of its bounding sphere), MuJoCo contacts as red dots, and equal
scales on x, y and z (``set_box_aspect``), with axes labelled in metres.
"""

from __future__ import annotations

import numpy as np

CONTACT_RGB = (0.95, 0.05, 0.05)
"""Colour of the contact markers (as the planar panels)."""
MESH = 12
"""Segments of the sphere and capsule meshes around each circle."""


def extent_3d(run) -> tuple[np.ndarray, np.ndarray]:
    """Corners ``(lo, hi)`` (3,) each, in [m], of the box holding every finite
    recorded position, goal and obstacle (bounding spheres), grown by the
    largest agent radius."""
    pts = run.pos.reshape(-1, 3)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    r = float(run.radius.max()) if run.radius.size else 0.0
    lo = np.minimum(pts.min(axis=0), run.goal.min(axis=0)) - r
    hi = np.maximum(pts.max(axis=0), run.goal.max(axis=0)) + r
    for o in run.obstacles:
        c, b = np.asarray(o.position, dtype=float), o.bounding_radius
        if c.shape == (3,):
            lo, hi = np.minimum(lo, c - b), np.maximum(hi, c + b)
    return lo, hi


def _sphere(center: np.ndarray, radius: float) -> tuple[np.ndarray, ...]:
    """Mesh (x, y, z), each (MESH + 1, MESH // 2 + 1), of a sphere."""
    u = np.linspace(0.0, 2.0 * np.pi, MESH + 1)
    v = np.linspace(0.0, np.pi, MESH // 2 + 1)
    x = center[0] + radius * np.outer(np.cos(u), np.sin(v))
    y = center[1] + radius * np.outer(np.sin(u), np.sin(v))
    z = center[2] + radius * np.outer(np.ones_like(u), np.cos(v))
    return x, y, z


def _capsule(center: np.ndarray, axis: np.ndarray, half: float, radius: float
             ) -> tuple[np.ndarray, ...]:
    """Mesh (x, y, z) of a capsule: a cylinder of ``radius`` along the unit
    ``axis`` from ``center - half axis`` to ``center + half axis`` with its
    hemispherical caps, one surface (rows run along the axis)."""
    a = axis / np.linalg.norm(axis)
    e1 = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    u = np.linspace(0.0, 2.0 * np.pi, MESH + 1)
    # Polar angle from -axis (0) to +axis (pi); the caps' equators sit at the ends.
    theta = np.linspace(0.0, np.pi, MESH // 2 + 2)
    along = -radius * np.cos(theta) + np.where(theta < np.pi / 2, -half, half)
    ring = radius * np.sin(theta)
    pts = (center[None, None, :] + along[:, None, None] * a
           + ring[:, None, None] * (np.cos(u)[None, :, None] * e1 + np.sin(u)[None, :, None] * e2))
    return pts[..., 0], pts[..., 1], pts[..., 2]


def _box_faces(center: np.ndarray, half: np.ndarray, R: np.ndarray) -> list[np.ndarray]:
    """The six faces (4, 3) of a box with half extents ``half`` (3,) turned by
    ``R`` (3, 3), local to world."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = center + (signs * half) @ R.T                     # (8, 3)
    faces = []
    for axis in range(3):
        for side in (-1, 1):
            idx = [k for k in range(8) if signs[k, axis] == side]
            a, b = [(i + 1) % 3 for i in (axis, axis + 1)]
            # Order the face's corners around it (not across a diagonal).
            ring = sorted(idx, key=lambda k: np.arctan2(signs[k, b], signs[k, a]))
            faces.append(corners[ring])
    return faces


def draw_obstacle_3d(ax, o, rgba) -> None:
    """One static obstacle in space (``ObstacleSpec`` with a 3-D position)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    from ..shapes.space import rotation

    c = np.asarray(o.position, dtype=float)
    face = (rgba[0], rgba[1], rgba[2], 0.35)
    if o.shape == "disc":
        ax.plot_surface(*_sphere(c, o.radius), color=face, linewidth=0, shade=True)
    elif o.shape == "box":
        ax.add_collection3d(Poly3DCollection(
            _box_faces(c, np.asarray(o.size, dtype=float), rotation(o)),
            facecolor=face, edgecolor=(0.3, 0.3, 0.3, 0.6), linewidth=0.4))
    elif o.shape == "capsule":
        ax.plot_surface(*_capsule(c, rotation(o)[:, 0], 0.5 * o.length, o.radius),
                        color=face, linewidth=0, shade=True)
    else:  # a plug-in shape: its bounding sphere
        ax.plot_wireframe(*_sphere(c, o.bounding_radius), color=face, linewidth=0.4)


def _arrows_3d(ax, p: np.ndarray, color, count: int, scale: float) -> None:
    """Arrowheads at ``count`` points evenly spaced by arc length, along the motion."""
    if count <= 0 or len(p) < 2:
        return
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 1e-9:
        return
    at, d = [], []
    for frac in (np.arange(count) + 0.5) / count:
        k = min(max(int(np.searchsorted(s, frac * s[-1])), 1), len(p) - 1)
        step = p[k] - p[k - 1]
        if np.linalg.norm(step) > 1e-12:
            at.append(p[k])
            d.append(step / np.linalg.norm(step))
    if at:
        at, d = np.array(at), np.array(d)
        ax.quiver(at[:, 0], at[:, 1], at[:, 2], d[:, 0], d[:, 1], d[:, 2],
                  length=scale, normalize=True, color=color, arrow_length_ratio=0.9,
                  linewidth=1.0)


def draw_run_3d(ax, run, *, arrows: int = 6, title: str = "") -> None:
    """Draw one 3-D run into a matplotlib ``Axes3D`` (``projection="3d"``).

    Args:
        ax: The 3-D axes.
        run: A :class:`mjcbf.viz.plot.RunData` with ``pos`` (T, N, 3).
        arrows: Arrowheads per path.
        title: Panel title (:func:`mjcbf.viz.plot.draw_run` passes
            :func:`mjcbf.viz.plot.panel_title`'s).
    """
    from ..world import OBSTACLE_RGBA, PASSIVE_RGBA, agent_color

    n = run.pos.shape[1]
    lo, hi = extent_3d(run)
    span = float(max(hi - lo)) or 1.0
    for o in run.obstacles:
        if len(o.position) == 3:
            draw_obstacle_3d(ax, o, OBSTACLE_RGBA)
    for i in range(n):
        color = PASSIVE_RGBA if run.passive[i] else agent_color(i, n)
        p = run.pos[:, i]
        ok = np.all(np.isfinite(p), axis=1)
        p = p[ok]
        if len(p) == 0:
            continue
        # The shadow on the panel's floor makes the depth of each path readable.
        ax.plot(p[:, 0], p[:, 1], np.full(len(p), lo[2]), "-", color=color, lw=0.6, alpha=0.25)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], "-", color=color, lw=1.4, solid_capstyle="round")
        ax.scatter(*p[0], marker="o", s=22, facecolors="none", edgecolors=[color],
                   linewidths=1.0, depthshade=False)
        if not run.passive[i]:
            ax.scatter(*run.goal[i], marker="x", s=26, c=[color], linewidths=1.5,
                       depthshade=False)
        _arrows_3d(ax, p, color, arrows, 0.04 * span)
        hit = run.contact[:, i][ok] if run.contact.shape[1] == n else np.zeros(len(p), bool)
        if np.any(hit):
            ax.scatter(p[hit, 0], p[hit, 1], p[hit, 2], marker="o", s=9, c=[CONTACT_RGB],
                       depthshade=False, zorder=5)
    margin = 0.05 * span
    ax.set_xlim(lo[0] - margin, hi[0] + margin)
    ax.set_ylim(lo[1] - margin, hi[1] + margin)
    ax.set_zlim(lo[2] - margin, hi[2] + margin)
    ax.set_box_aspect(tuple(float(x) for x in (hi - lo + 2 * margin)))
    for axis, label in zip((ax.xaxis, ax.yaxis, ax.zaxis), "xyz"):
        axis.set_label_text(f"{label} [m]", fontsize=7)
        axis.set_tick_params(labelsize=6, pad=0)
    ax.set_title(title, fontsize=9)


__all__ = ["draw_run_3d", "draw_obstacle_3d", "extent_3d"]
