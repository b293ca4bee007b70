"""Videos of saved run directories (``mjcbf render RUN_DIR``).

The world is rebuilt from ``scene.json`` and every state of
``trajectory.npz`` (``t``, ``qpos``, ``pos``, ``vel``, ``contact``) is shown
through the same :class:`~.frames.FrameSampler` as during a run.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np

from ...errors import RenderError
from ...rundir import check_trajectory, read_trajectory
from .backend import check_backend
from .frames import FrameState, expected_frames
from .options import VideoOptions
from .sink import check_video_path
from .video import RenderStats, Video, world_for_video

TRAJECTORY_KEYS = ("t", "qpos", "pos", "vel", "contact")


def load_run_dir(run_dir: str | Path):
    """``(scene, arrays)`` of a run directory; one-line :class:`RenderError` if unusable."""
    from ...errors import MjcbfError
    from ...scenefile import load_scene

    d = Path(run_dir)
    traj, scene_file = d / "trajectory.npz", d / "scene.json"
    arrays = read_trajectory(d, TRAJECTORY_KEYS, RenderError)
    if not scene_file.is_file():
        raise RenderError(f"RUN_DIR: {d} has no scene.json (not a run directory?)")
    try:
        scene = load_scene(scene_file)
    except MjcbfError as exc:
        raise RenderError(f"RUN_DIR: {exc}" if str(exc).startswith(str(scene_file))
                          else f"RUN_DIR: {scene_file}: {exc}")
    T = len(arrays["t"]) if np.ndim(arrays["t"]) else 0
    if T == 0 or any(np.ndim(arrays[k]) == 0 or len(arrays[k]) != T for k in TRAJECTORY_KEYS):
        raise RenderError(f"RUN_DIR: {traj}: arrays t, qpos, pos, vel, contact differ in length")
    check_trajectory(arrays, traj, RenderError)
    if arrays["pos"].shape[1] != scene.n_agents:
        raise RenderError(f"RUN_DIR: {traj} has {arrays['pos'].shape[1]} agents, scene.json "
                          f"{scene.n_agents}")
    return scene, arrays


def replay_states(arrays: dict[str, np.ndarray]) -> Iterable[FrameState]:
    """The saved trajectory as :class:`FrameState` s (float64 copies)."""
    for i in range(len(arrays["t"])):
        yield FrameState(float(arrays["t"][i]), np.asarray(arrays["qpos"][i], dtype=float),
                         np.asarray(arrays["pos"][i], dtype=float),
                         np.asarray(arrays["vel"][i], dtype=float),
                         np.asarray(arrays["contact"][i], dtype=bool))


def render_run(run_dir: str | Path, path: str | Path | None, options: VideoOptions, *,
               sink=None, overwrite: bool = False) -> RenderStats:
    """Render a saved run directory to ``path`` (mp4), or into ``sink``.

    The world is rebuilt from ``scene.json`` and every recorded state
    (``trajectory.npz``) is set with ``mj_forward``. With an undecimated
    trajectory (``record_every=1``, the default) the frames equal those of
    :class:`~.video.VideoJob` during the run. An existing file at ``path`` is
    replaced only with ``overwrite``.
    """
    check_backend()
    if sink is None:
        check_video_path(path, overwrite=overwrite)
    scene, arrays = load_run_dir(run_dir)
    world = world_for_video(scene, options)
    if arrays["qpos"].shape[1] != world.model.nq:
        raise RenderError(f"RUN_DIR: trajectory.npz qpos has {arrays['qpos'].shape[1]} "
                          f"columns, the rebuilt model nq={world.model.nq}")
    total = expected_frames(float(arrays["t"][-1]), options.fps)
    video = Video(world, path, options, sink=sink, total_frames=total, overwrite=overwrite)
    try:
        for state in replay_states(arrays):
            video.push(state)
    except BaseException:
        video.abort()
        raise
    video.finish()
    return video.stats


__all__ = ["TRAJECTORY_KEYS", "load_run_dir", "replay_states", "render_run"]
