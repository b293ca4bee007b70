"""Discoverability of scenes on the command line: ``mjcbf run --help`` names
the valid methods, vehicles and formations, ``mjcbf scenes`` lists the shipped
library, and default run directories are sanitised and distinct."""

import pytest

from mjcbf.cli import main
from mjcbf.controllers import METHODS
from mjcbf.formations import FORMATIONS
from mjcbf.scenefile import shipped_scenes
from mjcbf.vehicles import VEHICLES


def test_run_help_lists_methods_vehicles_and_formations(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())  # undo argparse's line wrapping
    for name in METHODS.names() + VEHICLES.names() + FORMATIONS.names():
        assert name in text, name
    assert "shipped scene" in text and "mjcbf scenes" in text and "scene file" in text


def test_scenes_lists_the_library_and_the_formations(capsys):
    assert main(["scenes"]) == 0
    out = capsys.readouterr().out
    for s in shipped_scenes():
        line = next(x for x in out.splitlines() if x.split()[:1] == [s.name])
        assert s.description in line
    for kind in FORMATIONS.names():
        assert any(x.split()[:1] == [kind] for x in out.splitlines()), kind
    assert main(["scenes", "--paths"]) == 0
    assert str(shipped_scenes()[0].path) in capsys.readouterr().out


def test_default_run_directory_stays_inside_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "circle", "--agents", "2", "--set", "duration=0.1",
                 "--set", "name=../../evil", "--quiet"]) == 0
    made = list(tmp_path.rglob("metrics.json"))
    assert len(made) == 1
    run_dir = made[0].parent
    assert run_dir.parent == tmp_path / "runs"
    assert ".." not in run_dir.name and "/" not in run_dir.name
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]


def test_agents_on_a_scene_file_gets_its_own_directory(tmp_path, monkeypatch, scenes_dir):
    monkeypatch.chdir(tmp_path)
    scene = str(scenes_dir / "circle4.toml")
    assert main(["run", scene, "--set", "duration=0.1", "--quiet"]) == 0
    assert main(["run", scene, "--agents", "6", "--set", "duration=0.1", "--quiet"]) == 0
    dirs = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert len(dirs) == 2
    six = [d for d in dirs if "-n6" in d]
    assert len(six) == 1 and six[0].startswith("circle4-cbfvo-s0-n6")
