"""What the render tests share: small scenes, a GL check, decoding and pixel
probes, and the one-line error check of the command line.

Not a test module (no ``test_`` prefix); the render tests import it.
"""

from __future__ import annotations

import colorsys
import subprocess

import numpy as np
import pytest

import mjcbf
from mjcbf.errors import RenderError
from mjcbf.viz.render import VideoOptions, ffmpeg_path

SMALL = VideoOptions(size=(160, 120), fps=10.0)


def gl_or_skip() -> None:
    """Skip (with the reason) when no OpenGL backend starts on this machine."""
    import mujoco

    from mjcbf.viz.render import open_renderer

    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    try:
        open_renderer(model, 32, 32).close()
    except RenderError as exc:
        pytest.skip(f"no OpenGL backend: {exc}")


@pytest.fixture(scope="module")
def gl():
    gl_or_skip()


def circle2(duration: float = 1.0):
    return mjcbf.load_scene(
        {"name": "c2", "timestep": 0.05, "duration": duration, "seed": 0,
         "formation": {"kind": "circle", "agents": 2, "radius": 3.0, "agent_radius": 0.5}})


def bump_scene():
    """Two passive agents driven into each other (MuJoCo contact around t = 0.6 s)
    and one controlled agent that stays at its goal."""
    return mjcbf.load_scene(
        {"name": "bump", "timestep": 0.05, "duration": 1.5, "seed": 0, "stop_at_goal": False,
         "agents": [
             {"position": [-1.0, 0.0], "goal": [-1.0, 0.0], "radius": 0.5,
              "velocity": [1.0, 0.0], "passive": True},
             {"position": [1.0, 0.0], "goal": [1.0, 0.0], "radius": 0.5,
              "velocity": [-1.0, 0.0], "passive": True},
             {"position": [0.0, 3.0], "goal": [0.0, 3.0], "radius": 0.5}]})


def ffprobe(path) -> str:
    """ffmpeg's description of a video file (stderr of ``ffmpeg -i``)."""
    proc = subprocess.run([ffmpeg_path(), "-hide_banner", "-i", str(path)],
                          capture_output=True, text=True)
    return proc.stderr


def decoded_frames(path) -> list[np.ndarray]:
    import imageio_ffmpeg

    gen = imageio_ffmpeg.read_frames(str(path))
    meta = gen.__next__()
    w, h = meta["size"]
    return [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in gen]


def patch(frame: np.ndarray, colrow: np.ndarray, half: int = 2) -> np.ndarray:
    """Median RGB in [0, 1] of a small square around pixel (col, row)."""
    c, r = (int(round(v)) for v in colrow)
    block = frame[r - half:r + half + 1, c - half:c + half + 1].reshape(-1, 3)
    return np.median(block, axis=0) / 255.0


def hue(rgb) -> float:
    return colorsys.rgb_to_hsv(*rgb[:3])[0]


def one_line_error(capsys, code, expected):
    """Exit status 2 and exactly one line ``mjcbf: error: ...``, containing ``expected``."""
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("mjcbf: error: "), err
    assert expected in err, err
    assert "Traceback" not in err
    return err

