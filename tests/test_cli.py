"""The CLI: a run writes its files; bad input gives one line, exit 2, nothing written."""

import json
import subprocess
import sys

import numpy as np
import pytest

from mjcbf.cli import main

BAD_SCENES = {
    "unknown_key": ('name = "x"\nspeed_of_light = 3\n[[agents]]\nposition = [0.0, 0.0]\n'
                    'goal = [1.0, 1.0]\n', "speed_of_light: unknown key"),
    "negative_radius": ('name = "x"\n[[agents]]\nposition = [0.0, 0.0]\ngoal = [1.0, 1.0]\n'
                        'radius = -0.5\n', "agents[0].radius: must be > 0"),
    "overlapping": ('name = "x"\n[[agents]]\nposition = [0.0, 0.0]\ngoal = [5.0, 0.0]\n'
                    '[[agents]]\nposition = [0.7, 0.0]\ngoal = [-5.0, 0.0]\n',
                    "agents[1].position: start overlaps agent 0"),
    "nan": ('name = "x"\ntimestep = nan\n[[agents]]\nposition = [0.0, 0.0]\n'
            'goal = [1.0, 1.0]\n', "timestep: must be a number, got NaN"),
    "nan_in_params": ('name = "x"\n[params]\nalpha_c = nan\n[[agents]]\nposition = [0.0, 0.0]\n'
                      'goal = [1.0, 1.0]\n', "params.alpha_c"),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENES))
def test_bad_scene_one_line_exit_2_nothing_written(case, tmp_path, capsys):
    text, expected = BAD_SCENES[case]
    scene = tmp_path / "bad.toml"
    scene.write_text(text)
    out = tmp_path / "out"
    code = main(["run", str(scene), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("mjcbf: error: "), err
    assert expected in err
    assert "Traceback" not in err
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [scene]


def test_missing_file(tmp_path, capsys):
    code = main(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "file not found" in err and err.count("\n") == 1


def test_bad_arguments_are_one_line_errors(tmp_path, capsys):
    assert main(["run", "circle", "--agents", "many"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--agents" in err
    assert main(["run", "circle", "--agents", "3", "--set", "params.k_u=-1",
                 "--out", str(tmp_path / "o")]) == 2
    assert "params.k_u" in capsys.readouterr().err
    assert main(["run", "spiral"]) == 2
    assert "built-in" in capsys.readouterr().err


def test_unwritable_out_is_reported_before_simulating(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["run", "circle", "--agents", "2", "--out", str(blocker), "--quiet"])
    assert code == 2 and "--out" in capsys.readouterr().err


def test_run_writes_metrics_and_trajectory(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["run", "circle", "--agents", "3", "--seed", "2", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "contacts" in printed and "controller time" in printed
    assert printed.splitlines()[0].endswith(")") and ": success (" in printed.splitlines()[0]
    m = json.loads((out / "metrics.json").read_text())
    for key in ("success", "episode_time", "collisions", "min_clearance", "agents", "steps",
                "qp_failures", "hard_row_violations", "controller_time_us", "qp_time_us",
                "seed", "method", "scene", "obstacle_collisions"):
        assert key in m, key
    assert m["agents"] == 3 and m["seed"] == 2 and m["method"] == "cbfvo"
    assert set(m["controller_time_us"]) == {"mean", "p95"}
    tr = np.load(out / "trajectory.npz")
    T = tr["t"].shape[0]
    assert tr["pos"].shape == (T, 3, 2) and tr["vel"].shape == (T, 3, 2)
    assert tr["radius"].shape == (3,) and tr["goal"].shape == (3, 2)
    assert tr["passive"].dtype == bool
    assert (out / "scene.json").exists()
    # No temporary directories left beside the run.
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_console_script_prints_no_traceback(tmp_path):
    scene = tmp_path / "bad.toml"
    scene.write_text(BAD_SCENES["negative_radius"][0])
    proc = subprocess.run([sys.executable, "-m", "mjcbf", "run", str(scene)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr


@pytest.mark.slow
def test_unusable_gl_backend_does_not_break_runs_without_video(tmp_path):
    import os

    env = dict(os.environ, MUJOCO_GL="no-such-backend")
    proc = subprocess.run([sys.executable, "-m", "mjcbf", "run", "circle", "--agents", "2",
                           "--out", str(tmp_path / "r"), "--quiet"],
                          capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    proc = subprocess.run([sys.executable, "-m", "mjcbf", "run", "circle", "--agents", "2",
                           "--out", str(tmp_path / "v"), "--video", str(tmp_path / "v.mp4")],
                          capture_output=True, text=True, env=env)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "MUJOCO_GL" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "v").exists()


def test_outputs_get_ordinary_permissions(tmp_path):
    import os
    import stat

    old = os.umask(0o022)
    try:
        out = tmp_path / "run"
        assert main(["run", "circle", "--agents", "2", "--out", str(out), "--quiet"]) == 0
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    assert stat.S_IMODE((out / "metrics.json").stat().st_mode) == 0o644
