"""Output files: unwritable paths refused before simulating, an mp4 written
whole or not at all, an existing file replaced only with ``--overwrite``."""

from __future__ import annotations

import numpy as np
import pytest

from mjcbf.cli import main
from mjcbf.errors import RenderError
from mjcbf.sim import write_run
from mjcbf.viz.render import FramePainter, Mp4Sink, VideoJob, VideoOptions
from render_support import (SMALL, circle2, decoded_frames, gl,  # noqa: F401 (gl: fixture)
                            one_line_error)

SENTINEL = b"not a video: a file of the user's"

def test_a_failure_while_rendering_leaves_no_file(gl, tmp_path, monkeypatch):
    calls = {"n": 0}
    real = FramePainter.paint

    def failing(self, state, trail):
        calls["n"] += 1
        if calls["n"] > 3:
            raise RuntimeError("boom")
        return real(self, state, trail)

    monkeypatch.setattr(FramePainter, "paint", failing)
    job = VideoJob(tmp_path / "v.mp4", SMALL)
    with pytest.raises(RuntimeError, match="boom"):
        job.run(circle2())
    job.abort()
    assert list(tmp_path.iterdir()) == []


def test_unwritable_video_paths(tmp_path, capsys):
    (tmp_path / "afile").write_text("x")
    cases = [(tmp_path / "missing" / "v.mp4", "does not exist"),
             (tmp_path / "afile" / "v.mp4", "does not exist"),
             (tmp_path / "v.avi", "must end in .mp4"),
             (tmp_path, "must end in .mp4")]
    for path, expected in cases:
        code = main(["run", "circle", "--agents", "2", "--out", str(tmp_path / "o"),
                     "--video", str(path), "--quiet"])
        one_line_error(capsys, code, expected)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_read_only_directory(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        import os
        if os.access(ro, os.W_OK):
            probe = ro / "probe"
            try:
                probe.write_text("x")
                probe.unlink()
                pytest.skip("running as a user who can write into a mode-0500 directory")
            except OSError:
                pass
        code = main(["run", "circle", "--agents", "2", "--out", str(tmp_path / "o"),
                     "--video", str(ro / "v.mp4"), "--quiet"])
        one_line_error(capsys, code, "--video: cannot write")
        assert list(ro.iterdir()) == [] and not (tmp_path / "o").exists()
    finally:
        ro.chmod(0o700)


def _sentinel(path):
    path.write_bytes(SENTINEL)
    return path


def _frames(n: int = 4) -> list[np.ndarray]:
    return [np.full((64, 96, 3), 40 * k, dtype=np.uint8) for k in range(n)]


def test_an_existing_file_is_refused_before_anything_is_written(tmp_path):
    target = _sentinel(tmp_path / "v.mp4")
    with pytest.raises(RenderError, match="--video: .*v.mp4 exists; pass --overwrite"):
        Mp4Sink(target, VideoOptions(size=(96, 64)))
    assert target.read_bytes() == SENTINEL
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


def test_a_file_that_appears_while_rendering_is_kept(tmp_path):
    target = tmp_path / "v.mp4"
    sink = Mp4Sink(target, VideoOptions(size=(96, 64)))
    for f in _frames():
        sink.add(f)
    _sentinel(target)
    with pytest.raises(RenderError, match="exists; pass --overwrite"):
        sink.commit()
    assert target.read_bytes() == SENTINEL
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]  # no temp file left


def test_overwrite_replaces_an_existing_file(tmp_path):
    target = _sentinel(tmp_path / "v.mp4")
    sink = Mp4Sink(target, VideoOptions(size=(96, 64)), overwrite=True)
    for f in _frames():
        sink.add(f)
    sink.commit()
    assert len(decoded_frames(target)) == 4
    assert sorted(p.name for p in tmp_path.iterdir()) == ["v.mp4"]


def test_run_video_replaces_a_file_only_with_overwrite(gl, tmp_path, capsys):
    video = _sentinel(tmp_path / "v.mp4")
    out = tmp_path / "run"
    argv = ["run", "circle", "--agents", "2", "--set", "duration=1.0", "--out", str(out),
            "--video", str(video), "--size", "96x64", "--fps", "10", "--quiet"]
    one_line_error(capsys, main(argv), f"--video: {video} exists; pass --overwrite")
    assert video.read_bytes() == SENTINEL and not out.exists()  # refused before simulating
    assert main(argv + ["--overwrite"]) == 0, capsys.readouterr().err
    assert len(decoded_frames(video)) == 11
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "v.mp4"]


def test_render_replaces_a_file_only_with_overwrite(gl, tmp_path, capsys):
    import mjcbf

    scene = circle2(duration=1.0)
    run_dir = write_run(mjcbf.run(scene), scene, tmp_path / "run")
    video = _sentinel(tmp_path / "r.mp4")
    argv = ["render", str(run_dir), "--video", str(video), "--size", "96x64", "--fps", "10",
            "--quiet"]
    one_line_error(capsys, main(argv), f"--video: {video} exists; pass --overwrite")
    assert video.read_bytes() == SENTINEL
    assert main(argv + ["--overwrite"]) == 0, capsys.readouterr().err
    frames = decoded_frames(video)
    assert len(frames) == 11 and frames[0].shape == (64, 96, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.mp4", "run"]
