"""The command line's data safety and bad-input cases a review found: each
refused before any simulation with one line (exit 2), or kept the user's data."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import mjcbf.sim
from mjcbf.cli import main
from mjcbf.errors import MjcbfError
from mjcbf.rundir import check_output_file, check_run_dir

SCENES = Path(__file__).resolve().parents[1] / "scenes"
SHORT = ["--set", "duration=0.5", "--quiet"]


def one_line(capsys, code: int, expected: str) -> str:
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert expected in err, err
    return err


def test_sweep_tables_are_not_replaced_without_overwrite_and_tags_stay_inside(tmp_path, capsys):
    notes = tmp_path / "notes.md"
    notes.write_text("my notes")
    sweep = ["sweep", "--methods", "cbfvo", "--agents", "2", "--seeds", "1", "--set",
             "duration=0.5", "--out", str(tmp_path / "sw"), "--quiet"]
    one_line(capsys, main([*sweep, "--table", str(notes)]), "pass --overwrite to replace it")
    assert notes.read_text() == "my notes"
    one_line(capsys, main([*sweep, "--tag", "../../escaped"]), "--tag: must be one name")
    assert not (tmp_path / "sw").exists() and not (tmp_path.parent / "escaped").exists()
    assert main([*sweep, "--table", str(notes), "--overwrite"]) == 0
    assert notes.read_text().startswith("Produced by") or "cbfvo" in notes.read_text()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_default_directory_of_another_scene_file_with_the_same_name(tmp_path, monkeypatch,
                                                                     capsys):
    monkeypatch.chdir(tmp_path)
    text = (SCENES / "circle2.toml").read_text()
    (tmp_path / "a.toml").write_text(text)
    (tmp_path / "b.toml").write_text(text.replace("seed = 0", "seed = 0\n"))
    assert main(["run", "a.toml", *SHORT]) == 0
    (run_dir,) = (tmp_path / "runs").iterdir()
    before = (run_dir / "metrics.json").read_text()
    one_line(capsys, main(["run", "b.toml", *SHORT]), "holds a run of another scene file")
    assert (run_dir / "metrics.json").read_text() == before
    assert main(["run", "a.toml", *SHORT]) == 0   # (the same file: replaced, as documented)


def test_an_interrupted_run_does_not_replace_a_finished_one(tmp_path, monkeypatch, capsys):
    out = tmp_path / "r"
    assert main(["run", str(SCENES / "circle2.toml"), "--out", str(out), *SHORT]) == 0
    before = (out / "metrics.json").read_text()
    real = mjcbf.sim.run

    def interrupted(scene, **kw):
        def hook(world, data, step, snap):
            if step == 3:
                raise KeyboardInterrupt
        return real(scene, on_step=hook, **kw)

    monkeypatch.setattr(mjcbf.sim, "run", interrupted)
    assert main(["run", str(SCENES / "circle2.toml"), "--out", str(out), *SHORT]) == 130
    assert "is kept" in capsys.readouterr().err
    assert (out / "metrics.json").read_text() == before
    assert json.loads((tmp_path / "r-interrupted" / "metrics.json").read_text())["outcome"] \
        == "interrupted"


def test_video_inside_the_run_directory_is_refused_before_simulating(tmp_path, capsys):
    out = tmp_path / "r"
    assert main(["run", str(SCENES / "circle2.toml"), "--out", str(out), *SHORT]) == 0
    files = sorted(p.name for p in out.iterdir())
    code = main(["run", str(SCENES / "circle2.toml"), "--out", str(out), "--video",
                 str(out / "movie.mp4"), *SHORT])
    one_line(capsys, code, "is inside the run directory")
    assert sorted(p.name for p in out.iterdir()) == files
    code = main(["run", str(SCENES / "circle2.toml"), "--out", str(tmp_path / "same.mp4"),
                 "--video", str(tmp_path / "same.mp4"), *SHORT])
    one_line(capsys, code, "is inside the run directory")
    assert not (tmp_path / "same.mp4").exists()


def test_read_only_files_and_unmakeable_directories(tmp_path, monkeypatch):
    ro = tmp_path / "mine.mp4"
    ro.write_text("x")
    os.chmod(ro, 0o444)
    with pytest.raises(MjcbfError, match="file is read-only"):
        check_output_file(ro, "--video", (".mp4",), overwrite=True)   # (root too)
    if Path("/proc/self").is_dir():
        with pytest.raises(MjcbfError, match="--out: cannot create /proc/mjcbf"):
            check_run_dir("/proc/mjcbf")
    empty = tmp_path / "mnt"
    empty.mkdir()
    monkeypatch.setattr(os.path, "ismount", lambda p: Path(p) == empty)
    with pytest.raises(MjcbfError, match="is a mount point"):
        check_run_dir(empty)


@pytest.mark.parametrize("content,args,expected", [
    ("[1, 2]", ["--set", "duration=1"], "scene: must be a table (a JSON object), got a list"),
    ("null", ["--seed", "1"], "scene: must be a table (a JSON object), got nothing"),
    (None, ["--set", "timestep=1e-300"], "timestep: 1e-300 s makes 6e+301 steps"),
    (None, ["--set", "params.input_sides=1e12"], "params.input_sides: must be an integer in"),
    (None, ["--set", "formation.radius=1e300"], "must be within +-1e+06 m"),
])
def test_bad_scenes_are_one_line_errors(content, args, expected, tmp_path, capsys):
    scene = str(SCENES / "circle4.toml")
    if content is not None:
        scene = str(tmp_path / "s.json")
        Path(scene).write_text(content)
    one_line(capsys, main(["run", scene, "--out", str(tmp_path / "o"), "--quiet", *args]),
             expected)
    assert not (tmp_path / "o").exists()


def test_mixed_planar_and_3d_agents(tmp_path, capsys):
    (tmp_path / "m.toml").write_text(
        'name = "m"\n[[agents]]\nposition = [0.0, 0.0]\ngoal = [5.0, 0.0]\n'
        '[[agents]]\ndynamics = "double_integrator_3d"\nposition = [0.0, 5.0, 1.0]\n'
        'goal = [5.0, 5.0, 1.0]\n')
    one_line(capsys, main(["run", str(tmp_path / "m.toml"), "--quiet"]),
             "agents: one scene moves in one dimension; agents 0 has 2 coordinates")


@pytest.mark.parametrize("key,value,expected", [
    ("radius", np.zeros(1), "radius must have shape (2,)"),
    ("pos", np.full((21, 2, 2), np.nan), "pos has non-finite values"),
    ("t", np.array(["a"] * 21), "t must be numeric"),
    ("contact", np.zeros((2, 2), dtype=bool), "contact must have shape"),
])
def test_plot_and_render_refuse_malformed_trajectories(key, value, expected, tmp_path, capsys):
    run = tmp_path / "r"
    assert main(["run", str(SCENES / "circle2.toml"), "--out", str(run), "--set",
                 "duration=1.0", "--quiet"]) == 0
    with np.load(run / "trajectory.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays[key] = value
    np.savez(run / "trajectory.npz", **arrays)
    one_line(capsys, main(["plot", str(run), "--out", str(tmp_path / "f.png")]), expected)
    assert not (tmp_path / "f.png").exists()
    if key != "contact":   # (render's own length check names all five arrays)
        one_line(capsys, main(["render", str(run), "--video", str(tmp_path / "v.mp4")]),
                 expected)


def test_clearer_messages(tmp_path, capsys):
    one_line(capsys, main(["run", "doorway", "--agents", "4", "--quiet"]),
             "--agents: sets a [formation]'s agent count")
    (tmp_path / "bad.json").write_text('{"name": ')
    one_line(capsys, main(["run", str(tmp_path / "bad.json"), "--quiet"]), "is not valid JSON")
    err = one_line(capsys, main(["run", "nosuchscene", "--quiet"]),
                   "no such file, shipped scene or built-in formation 'nosuchscene'")
    assert "<scene>" not in err


def test_sweep_refuses_the_working_directory(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    one_line(capsys, main(["sweep", "--methods", "cbfvo", "--agents", "2", "--seeds", "1",
                           "--out", ".", "--quiet"]), "it is the working directory")
    assert list(tmp_path.iterdir()) == []


def test_override_and_scheme_errors_name_the_scene_file(capsys):
    scene = str(SCENES / "circle4.toml")
    one_line(capsys, main(["run", scene, "--set", "duration", "--quiet"]),
             f"{scene}: --set: expected key=value, got 'duration'")
    one_line(capsys, main(["run", scene, "--set", 'deadlock.scheme="zzz"', "--quiet"]),
             f"{scene}: deadlock.scheme: unknown deadlock scheme 'zzz'")


def _load_with(override: str):
    import mjcbf

    return mjcbf.load_scene(SCENES / "circle2.toml", overrides=[override])


def test_a_scene_error_in_a_worker_keeps_its_message():
    """A SceneError pickles (it came back from a worker as 'its worker process
    died' before: unpickling it needed its two arguments)."""
    import pickle

    from mjcbf.errors import SceneError
    from mjcbf.experiments import run_tasks

    e = pickle.loads(pickle.dumps(SceneError("a.b", "is bad", "x.toml")))
    assert (str(e), e.field, e.problem, e.source) == ("x.toml: a.b: is bad", "a.b", "is bad",
                                                      "x.toml")
    with pytest.raises(MjcbfError, match=r"circle2.toml: params.nosuch: unknown parameter"):
        run_tasks(_load_with, [("params.nosuch=1",)], workers=1)
