"""Trajectory figures: one panel per run, agent colours on the paths, scale bar,
grid layout, one-line errors and nothing half-written."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mjcbf
from mjcbf.cli import main
from mjcbf.errors import MjcbfError
from mjcbf.sim import write_run
from mjcbf.viz.plot import RunData, draw_run, load_run, nice_length, panel_title, plot_runs
from mjcbf.world import agent_color


def _scene(n: int, obstacles: bool = False):
    doc = {"name": f"c{n}", "timestep": 0.05, "duration": 3.0, "seed": 0,
           "formation": {"kind": "circle", "agents": n, "radius": 3.0, "agent_radius": 0.4}}
    if obstacles:
        doc["obstacles"] = [{"position": [0.0, 0.0], "radius": 0.6}]
    return mjcbf.load_scene(doc)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("runs")
    out = []
    for n, obs in ((2, False), (3, True), (4, False)):
        scene = _scene(n, obs)
        out.append(write_run(mjcbf.run(scene), scene, base / f"c{n}"))
    return out


def _image(path):
    import matplotlib.image

    img = matplotlib.image.imread(str(path))
    return img[..., :3]


def test_one_panel_per_run_in_a_grid(runs, tmp_path):
    one = plot_runs(runs[:1], tmp_path / "one.png", dpi=50, panel_size=2.0)
    grid = plot_runs(runs, tmp_path / "grid.png", cols=2, dpi=50, panel_size=2.0)
    row = plot_runs(runs, tmp_path / "row.png", dpi=50, panel_size=2.0)
    h1, w1 = _image(one).shape[:2]
    hg, wg = _image(grid).shape[:2]
    hr, wr = _image(row).shape[:2]
    assert (h1, w1) == (100, 100)
    assert (hg, wg) == (200, 200)  # 3 panels, 2 columns -> 2 rows
    assert (hr, wr) == (100, 300)  # default: one row
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.png", "one.png", "row.png"]


def test_paths_are_drawn_in_the_agents_colours(runs, tmp_path):
    fig = plot_runs(runs[2:3], tmp_path / "f.png", dpi=100)
    img = _image(fig)
    for i in range(4):
        c = np.array(agent_color(i, 4)[:3])
        close = np.all(np.abs(img - c) < 0.06, axis=-1)
        assert close.sum() > 20, (i, close.sum())
    # Nothing red: no contacts in this run.
    red = (img[..., 0] > 0.85) & (img[..., 1] < 0.15) & (img[..., 2] < 0.15)
    assert red.sum() == 0


def test_obstacles_are_grey_and_contacts_red(runs, tmp_path):
    run = load_run(runs[1])
    assert len(run.obstacles) == 1
    fig = plot_runs([runs[1]], tmp_path / "obs.png", dpi=80)
    img = _image(fig)
    grey = np.all(np.abs(img - 0.45) < 0.02, axis=-1)
    assert grey.sum() > 100
    # A forced contact mark: set one contact flag and draw again.
    data = dict(np.load(runs[1] / "trajectory.npz"))
    data["contact"][len(data["t"]) // 2, 0] = True
    hit = tmp_path / "hit"
    hit.mkdir()
    np.savez(hit / "trajectory.npz", **data)
    img = _image(plot_runs([hit], tmp_path / "hit.png", dpi=80))
    red = (img[..., 0] > 0.85) & (img[..., 1] < 0.2) & (img[..., 2] < 0.2)
    assert red.sum() > 3


def test_titles_and_scale_bar_length(runs):
    run = load_run(runs[0])
    assert panel_title(run) == "cbfvo, N=2, 0 collisions"
    assert nice_length(10.0) == 2.0
    assert nice_length(7.2) == 1.0
    assert nice_length(30.0) == 5.0
    assert nice_length(0.9) == pytest.approx(0.1)


def test_cli_plot(runs, tmp_path, capsys):
    out = tmp_path / "fig.png"
    code = main(["plot", *map(str, runs), "--out", str(out), "--cols", "3", "--dpi", "40"])
    assert code == 0
    assert "3 panels" in capsys.readouterr().out
    assert _image(out).shape[:2] == (128, 384)


def _one_line_error(capsys, code, expected):
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("mjcbf: error: "), err
    assert expected in err, err


def test_bad_inputs(runs, tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    cases = [
        ([str(empty), "--out", str(tmp_path / "f.png")], "has no trajectory.npz"),
        ([str(tmp_path / "nope"), "--out", str(tmp_path / "f.png")], "is not a directory"),
        ([str(runs[0]), "--out", str(tmp_path / "f.jpg2")], "--out: must end in"),
        ([str(runs[0]), "--out", str(tmp_path / "no" / "f.png")], "does not exist"),
        ([str(runs[0]), "--out", str(tmp_path / "f.png"), "--cols", "0"], "--cols: must be >= 1"),
        ([str(runs[0]), "--out", str(tmp_path / "f.png"), "--dpi", "0"], "--dpi: must be in"),
        # one bad directory among good ones: nothing is drawn
        ([str(runs[0]), str(empty), "--out", str(tmp_path / "f.png")], "has no trajectory.npz"),
    ]
    for argv, expected in cases:
        _one_line_error(capsys, main(["plot", *argv]), expected)
    assert [p.name for p in tmp_path.iterdir()] == ["empty"]
    assert list(empty.iterdir()) == []


def test_obstacles_are_drawn_with_the_outline_of_their_shape():
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    from mjcbf.shapes import SHAPES

    scene = mjcbf.load_scene(
        {"name": "shapes", "timestep": 0.05, "duration": 1.0, "seed": 0,
         "formation": {"kind": "circle", "agents": 2, "radius": 4.0, "agent_radius": 0.4},
         "obstacles": [{"position": [0.0, 0.0], "radius": 0.6},
                       {"shape": "box", "position": [2.0, 1.0], "size": [0.5, 0.2],
                        "yaw": 0.3},
                       {"shape": "capsule", "position": [-2.0, -1.0], "radius": 0.3,
                        "length": 1.2, "yaw": -0.7}]})
    pos = np.stack([np.array([[-4.0, 0.0], [4.0, 0.0]]), np.array([[4.0, 0.0], [-4.0, 0.0]])])
    run = RunData(path=Path("shapes"), t=np.array([0.0, 1.0]), pos=pos,
                  radius=np.full(2, 0.4), goal=pos[-1], passive=np.zeros(2, bool),
                  contact=np.zeros((2, 2), bool), obstacles=scene.obstacles, metrics={})
    ax = Figure().subplots()
    draw_run(ax, run, arrows=0)
    drawn = [p for p in ax.patches if isinstance(p, Polygon)]
    assert len(drawn) == len(scene.obstacles) == 3
    for o, patch in zip(scene.obstacles, drawn):
        want = SHAPES.get(o.shape)().outline(o)
        assert np.allclose(patch.get_xy()[:len(want)], want), o.shape


SENTINEL = b"not a figure: a file of the user's"


def test_an_existing_figure_is_replaced_only_with_overwrite(runs, tmp_path, capsys):
    fig = tmp_path / "f.png"
    fig.write_bytes(SENTINEL)
    argv = ["plot", str(runs[0]), "--out", str(fig), "--dpi", "40"]
    _one_line_error(capsys, main(argv), f"--out: {fig} exists; pass --overwrite to replace it")
    assert fig.read_bytes() == SENTINEL
    with pytest.raises(MjcbfError, match="exists; pass --overwrite"):
        plot_runs(runs[:1], fig, dpi=40)
    assert fig.read_bytes() == SENTINEL
    assert main(argv + ["--overwrite", "--quiet"]) == 0
    assert _image(fig).shape[:2] == (128, 128)
    assert plot_runs(runs[:1], fig, dpi=20, overwrite=True) == fig
    assert _image(fig).shape[:2] == (64, 64)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]
