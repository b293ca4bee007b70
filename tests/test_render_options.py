"""Video options: frame size and rate checked before simulating (one line,
exit 2, nothing written), and video options without a video refused."""

from __future__ import annotations

import pytest

from mjcbf.cli import main
from mjcbf.errors import RenderError
from mjcbf.viz.render import VideoOptions, parse_size
from render_support import one_line_error


@pytest.mark.parametrize("size,expected", [
    ("641x480", "--size: width must be even"),
    ("640x0", "--size: height must be a positive integer"),
    ("0x0", "--size: width must be a positive integer"),
    ("640", "--size: expected WIDTHxHEIGHT"),
    ("axb", "--size: expected WIDTHxHEIGHT"),
    ("10000x480", "--size: width must be <= 8192"),
])
def test_bad_size(size, expected, tmp_path, capsys):
    code = main(["run", "circle", "--agents", "2", "--out", str(tmp_path / "o"),
                 "--video", str(tmp_path / "v.mp4"), "--size", size, "--quiet"])
    one_line_error(capsys, code, expected)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fps", ["0", "-5", "nan", "inf", "1e-9"])
def test_bad_fps(fps, tmp_path, capsys):
    code = main(["run", "circle", "--agents", "2", "--out", str(tmp_path / "o"),
                 "--video", str(tmp_path / "v.mp4"), "--fps", fps, "--quiet"])
    one_line_error(capsys, code, "--fps: must be in [0.1, 1000]")
    assert list(tmp_path.iterdir()) == []


def test_parse_size():
    assert parse_size("640x480") == (640, 480)
    assert parse_size("1920X1080") == (1920, 1080)
    with pytest.raises(RenderError):
        parse_size("640x481")


@pytest.mark.parametrize("argv,flag", [(["--size", "320x240"], "--size"),
                                       (["--fps", "10"], "--fps"),
                                       (["--size", "640x480"], "--size"),
                                       (["--overwrite"], "--overwrite")])
def test_video_options_without_a_video_are_refused(argv, flag, tmp_path, capsys):
    code = main(["run", "circle", "--agents", "2", "--out", str(tmp_path / "o"), *argv])
    one_line_error(capsys, code, f"{flag}: applies to the video only; add --video")
    assert list(tmp_path.iterdir()) == []


def test_video_options_defaults():
    from mjcbf.cli.render import video_options

    class Args:
        size = None
        fps = None

    assert video_options(Args()) == VideoOptions()
    Args.size, Args.fps = "320x240", 12.5
    assert video_options(Args(), progress=True) == VideoOptions(size=(320, 240), fps=12.5,
                                                                progress=True)
