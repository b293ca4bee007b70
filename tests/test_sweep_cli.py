"""``mjcbf sweep``: tables and reuse, and every check made before the first run."""

import sys
from pathlib import Path

import pytest

import mjcbf.experiments as experiments
from mjcbf.cli import main
from mjcbf.cli import sweep as cli_sweep

SCENE = str(Path(__file__).resolve().parents[1] / "scenes" / "circle{n}.toml")


def _args(tmp_path, *extra):
    return ["sweep", "--methods", "vo", "--agents", "2", "--seeds", "1", "--scene", SCENE,
            "--set", "duration=2", "--out", str(tmp_path / "runs"), "--workers", "1", *extra]


@pytest.fixture
def no_runs(monkeypatch):
    """Fail the test if the sweep gets as far as opening an executor or running."""
    def refuse(*args, **kwargs):
        raise AssertionError("the sweep started although a check should have failed")

    monkeypatch.setattr(experiments, "open_executor", refuse)
    monkeypatch.setattr(experiments, "run_sweep", refuse)


def _one_line_error(capsys, *needles):
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


def test_cli_sweep_writes_tables_and_reuses(tmp_path, capsys):
    args = _args(tmp_path, "--table", str(tmp_path / "t.md"), "--csv", str(tmp_path / "t.csv"))
    assert main(args) == 0
    assert "| 2 | vo (VO) | 1 |" in (tmp_path / "t.md").read_text()
    capsys.readouterr()
    assert main(args) == 2   # (the tables exist: not replaced without --overwrite)
    _one_line_error(capsys, "--table: ", "exists; pass --overwrite to replace it")
    assert main([*args, "--overwrite"]) == 0
    out = capsys.readouterr()
    assert "0 runs simulated, 1 reused" in out.out and "\r" not in out.err


def test_cli_sweep_errors_are_one_line(capsys, no_runs):
    assert main(["sweep", "--methods", "nope"]) == 2
    _one_line_error(capsys, "--methods: unknown nope")
    assert main(["sweep", "--methods", "vo", "--executor", "ftp://x"]) == 2
    _one_line_error(capsys, "--executor")


@pytest.mark.parametrize("flag", ["--table", "--csv"])
def test_bad_output_path_fails_before_any_run(tmp_path, capsys, no_runs, flag):
    (tmp_path / "file").write_text("x")
    assert main(_args(tmp_path, flag, str(tmp_path / "file" / "t.out"))) == 2
    _one_line_error(capsys, f"{flag}: cannot write", "is not a directory")
    assert main(_args(tmp_path, flag, str(tmp_path))) == 2
    _one_line_error(capsys, f"{flag}: {tmp_path} is a directory")
    assert not (tmp_path / "runs").exists()


def test_bad_out_fails_before_any_run(tmp_path, capsys, no_runs):
    (tmp_path / "file").write_text("x")
    args = _args(tmp_path)
    args[args.index("--out") + 1] = str(tmp_path / "file")
    assert main(args) == 2
    _one_line_error(capsys, "--out: ", "is not a directory")


def test_bad_scene_for_one_agent_count_fails_before_any_run(tmp_path, capsys, no_runs):
    args = _args(tmp_path)
    args[args.index("--agents") + 1] = "2,3"      # there is no scenes/circle3.toml
    assert main(args) == 2
    _one_line_error(capsys, "circle3")


def test_missing_pyrvo(tmp_path, capsys, monkeypatch, no_runs):
    monkeypatch.setitem(sys.modules, "pyrvo", None)   # `import pyrvo` now raises ImportError
    args = _args(tmp_path)
    args[args.index("--methods") + 1] = "vo,orca"
    assert main(args) == 2
    _one_line_error(capsys, "--methods: 'orca' needs pyrvo", "mjcbf[peers]")
    # Without --methods, orca is left out, in one line, and the rest runs.
    methods = cli_sweep.select_methods(None)
    assert "orca" not in methods and "cbfvo" in methods
    _one_line_error(capsys, "leaving out orca", "pyrvo")


def test_default_methods_with_every_dependency(capsys):
    pytest.importorskip("pyrvo")
    assert "orca" in cli_sweep.select_methods(None)
    assert capsys.readouterr().err == ""


def test_missing_dask(tmp_path, capsys, monkeypatch, no_runs):
    monkeypatch.setitem(sys.modules, "distributed", None)
    assert main(_args(tmp_path, "--executor", "dask://127.0.0.1:8786")) == 2
    _one_line_error(capsys, "--executor: dask needs the extra", "mjcbf[cluster]")


def test_ctrl_c_exits_130(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(experiments, "run_sweep", interrupted)
    assert main(_args(tmp_path)) == 130
    assert "interrupted" in capsys.readouterr().err
