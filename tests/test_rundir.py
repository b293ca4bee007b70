"""Data safety of run directories (mjcbf.rundir): mjcbf never deletes or
overwrites what it did not write, and a run directory is written whole or not
at all."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import mjcbf
from mjcbf.cli import main
from mjcbf.errors import MjcbfError
from mjcbf.rundir import MARKER, check_run_dir, read_marker, safe_name

SCENE = str(Path(__file__).resolve().parents[1] / "scenes" / "circle2.toml")


@pytest.fixture(scope="module")
def result():
    scene = mjcbf.load_scene(SCENE, overrides=["duration=1"])
    return scene, mjcbf.run(scene)


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    return err


def test_existing_user_directory_is_refused_and_kept(tmp_path, capsys):
    d = tmp_path / "thesis"
    d.mkdir()
    (d / "thesis.tex").write_text("years of work")
    assert main(["run", SCENE, "--out", str(d), "--quiet"]) == 2
    assert "not a mjcbf run directory" in _one_line_error(capsys)
    assert (d / "thesis.tex").read_text() == "years of work" and len(list(d.iterdir())) == 1


def test_out_dot_is_refused_and_the_working_directory_untouched(tmp_path, monkeypatch, capsys):
    (tmp_path / "sentinel.txt").write_text("keep")
    monkeypatch.chdir(tmp_path)
    assert main(["run", SCENE, "--out", ".", "--quiet"]) == 2
    assert "working directory" in _one_line_error(capsys)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sentinel.txt"]


@pytest.mark.parametrize("where", ["root", "home", "ancestor"])
def test_protected_directories_are_always_refused(where, tmp_path, monkeypatch):
    sub = tmp_path / "a" / "b"
    sub.mkdir(parents=True)
    monkeypatch.chdir(sub)
    target = {"root": Path("/"), "home": Path.home(), "ancestor": tmp_path}[where]
    with pytest.raises(MjcbfError, match="refusing"):
        check_run_dir(target)


def test_write_run_keeps_a_user_directory(result, tmp_path):
    scene, res = result
    d = tmp_path / "mine"
    d.mkdir()
    (d / "data.csv").write_text("1,2,3")
    with pytest.raises(MjcbfError, match="not a mjcbf run directory"):
        mjcbf.write_run(res, scene, d)
    assert (d / "data.csv").read_text() == "1,2,3"


def test_a_marked_run_is_replaced_but_a_file_a_user_added_stops_it(result, tmp_path):
    scene, res = result
    out = mjcbf.write_run(res, scene, tmp_path / "run")
    assert sorted(read_marker(out)) == ["metrics.json", "scene.json", "trajectory.npz"]
    before = (out / "metrics.json").stat().st_mtime_ns
    mjcbf.write_run(res, scene, out)            # only mjcbf's files: replaced whole
    assert (out / MARKER).exists() and (out / "metrics.json").stat().st_mtime_ns >= before
    (out / "notes.txt").write_text("my notes")
    with pytest.raises(MjcbfError, match="notes.txt"):
        mjcbf.write_run(res, scene, out)
    assert (out / "notes.txt").read_text() == "my notes"


def test_an_empty_directory_may_hold_a_run(result, tmp_path):
    scene, res = result
    (tmp_path / "empty").mkdir()
    out = mjcbf.write_run(res, scene, tmp_path / "empty")
    assert json.loads((out / "metrics.json").read_text())["scene"] == "circle2"


def test_a_failing_write_leaves_the_previous_run_and_no_debris(result, tmp_path):
    scene, res = result
    out = mjcbf.write_run(res, scene, tmp_path / "run")
    old = (out / "metrics.json").read_bytes()

    def broken(path):
        raise OSError("disk full")

    with pytest.raises(OSError):
        mjcbf.write_run(res, scene, out, extra_files={"video.mp4": broken})
    assert (out / "metrics.json").read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]   # no temporary directory left


@pytest.mark.parametrize("text,expected", [("../../evil", "____evil"), ("a/b", "a_b"),
                                           (".hidden", "hidden"), ("", "run")])
def test_names_are_one_path_component(text, expected):
    assert safe_name(text) == expected and "/" not in safe_name(text)
