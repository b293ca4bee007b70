"""``mjcbf compare`` / :func:`mjcbf.sim.compare.compare_runs` on hand-made
pairs of run directories: identical runs, one position changed in one frame,
another machine's numerics, another scene, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import mjcbf
from mjcbf.cli import main
from mjcbf.errors import MjcbfError
from mjcbf.sim.compare import THRESHOLDS, compare_runs, divergence, report

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    scene = mjcbf.load_scene(ROOT / "scenes" / "circle4.toml", overrides=["duration=4"])
    return mjcbf.write_run(mjcbf.run(scene), scene, tmp_path_factory.mktemp("runs") / "a")


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _edit_npz(d: Path, key: str, edit) -> None:
    with np.load(d / "trajectory.npz") as z:
        arrays = {k: z[k] for k in z.files}
    arrays[key] = edit(arrays[key].copy())
    np.savez(d / "trajectory.npz", **arrays)


def test_a_run_and_its_rerun_are_the_same_to_the_bit(run_dir, tmp_path, capsys):
    scene = mjcbf.load_scene(ROOT / "scenes" / "circle4.toml", overrides=["duration=4"])
    b = mjcbf.write_run(mjcbf.run(scene), scene, tmp_path / "b")
    c = compare_runs(run_dir, b)
    assert c.same and c.made_alike and c.scene == () and c.arrays == ()
    assert c.divergence.first_frame is None and c.divergence.max_gap == 0.0
    assert main(["compare", str(run_dir), str(b)]) == 0
    out = capsys.readouterr().out
    assert "the same run to the bit" in out and "positions the same to the bit" in out


def test_one_position_moved_in_one_frame_is_found_there(run_dir, tmp_path, capsys):
    b = _copy(run_dir, tmp_path / "b")
    t = np.load(run_dir / "trajectory.npz")["t"]

    def move(pos):
        pos[10, 2, 0] += 3e-7       # agent 2, frame 10
        return pos

    _edit_npz(b, "pos", move)
    c = compare_runs(run_dir, b)
    d = c.divergence
    assert not c.same and c.arrays == ("pos",)
    assert d.first_frame == 10 and d.first_time == float(t[10])
    assert d.beyond[THRESHOLDS[0]] == float(t[10]) and d.beyond[1e-6] is None
    assert d.max_agent == 2 and d.max_time == float(t[10])
    assert d.max_gap == pytest.approx(3e-7, rel=1e-6)
    assert c.made_alike      # (the files say so: then it is no rounding from elsewhere)
    assert main(["compare", str(run_dir), str(b)]) == 1
    out = capsys.readouterr().out
    assert f"differ from t = {t[10]:.2f} s (frame 10 of {len(t)})" in out
    assert "never by > 1e-6 m" in out and "nondeterministic run is a bug" in out


def test_another_machines_numerics_are_named(run_dir, tmp_path, capsys):
    b = _copy(run_dir, tmp_path / "b")
    m = json.loads((b / "metrics.json").read_text())
    m["provenance"]["numerics"]["cpu"] = "Some Other CPU"
    m["min_h_c"] = m["min_h_c"] + 1e-12
    (b / "metrics.json").write_text(json.dumps(m))
    c = compare_runs(run_dir, b)
    assert set(c.provenance) == {"numerics.cpu"} and not c.made_alike
    assert set(c.metrics) == {"min_h_c"} and not c.same
    main(["compare", str(run_dir), str(b)])
    out = capsys.readouterr().out
    assert "numerics.cpu" in out and "Some Other CPU" in out
    assert "rounding-level differences are expected" in out


def test_another_scene_is_named_by_its_keys(run_dir, tmp_path):
    scene = mjcbf.load_scene(ROOT / "scenes" / "circle4.toml",
                             overrides=["duration=4", "params.alpha_vo=20"])
    b = mjcbf.write_run(mjcbf.run(scene), scene, tmp_path / "b")
    c = compare_runs(run_dir, b)
    assert c.scene == ("params.alpha_vo",) and not c.same
    assert "the scenes differ" in report(c)


def test_runs_of_other_sizes_or_instants_are_not_compared_frame_by_frame():
    t = np.arange(5) * 0.1
    p = np.zeros((5, 3, 2))
    assert "not comparable" in divergence(t, p, np.zeros((5, 4, 2))).why
    assert "different instants" in divergence(t, p, p, t * 2).why
    shorter = divergence(t, p, p[:3], t[:3])
    assert shorter.common == 3 and shorter.first_frame is None and not shorter.why


def test_bad_input_is_one_line_naming_the_run(run_dir, tmp_path, capsys):
    with pytest.raises(MjcbfError, match=r"^RUN_B: .* is not a directory$"):
        compare_runs(run_dir, tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    assert main(["compare", str(tmp_path / "empty"), str(run_dir)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mjcbf: error: RUN_A: ") and "trajectory.npz" in err
    assert len(err.splitlines()) == 1
