"""Off-screen videos of a run: MuJoCo's ``Renderer`` frames, H.264 mp4 via mediapy.

Two ways to get a video, which produce the same frames:

* during a run, :class:`VideoJob` passes a hook to :func:`mjcbf.sim.run`
  (``on_step``) that sees every physics step;
* from a saved run directory, :func:`render_run` rebuilds the world from
  ``scene.json`` and replays ``trajectory.npz`` (``t``, ``qpos``, ``pos``,
  ``vel``, ``contact``).

Both feed the same :class:`FrameSampler` with one :class:`FrameState` per
simulation state (:mod:`.frames`); :class:`FramePainter` paints each frame
(:mod:`.painter`, with the :class:`TopCamera` of :mod:`.camera`) and a sink
takes it (:mod:`.sink`). :mod:`.options` holds the looks, :mod:`.backend`
the checks of the OpenGL backend and of ffmpeg.
"""

from __future__ import annotations

from .backend import KNOWN_GL_BACKENDS, check_backend, ffmpeg_path, open_renderer
from .camera import TopCamera
from .frames import FrameSampler, FrameState, expected_frames
from .options import MAX_SIDE, VideoOptions, parse_size
from .painter import CONTACT_RGBA, FramePainter
from .replay import TRAJECTORY_KEYS, load_run_dir, render_run, replay_states
from .sink import FrameList, Mp4Sink, check_video_path
from .video import RenderStats, Video, VideoJob, video_summary, world_for_video

__all__ = ["VideoOptions", "TopCamera", "FrameState", "FrameSampler", "FramePainter", "Mp4Sink",
           "Video", "VideoJob", "RenderStats", "FrameList", "render_run", "load_run_dir",
           "replay_states", "expected_frames", "parse_size", "check_backend",
           "check_video_path", "ffmpeg_path", "open_renderer", "world_for_video",
           "video_summary", "CONTACT_RGBA", "MAX_SIDE", "KNOWN_GL_BACKENDS", "TRAJECTORY_KEYS"]
