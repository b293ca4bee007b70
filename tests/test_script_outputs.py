"""scripts/: an output file that exists is replaced only with ``--overwrite``
or when git can give it back (``scripts/_output.py``); bad arguments are one
line, before any work. The per-script sweep is slow (a subprocess each)."""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "scripts"


def _module(name: str):
    sys.path.insert(0, str(SCRIPTS))
    spec = importlib.util.spec_from_file_location(f"_test_{name}", SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture
def repo(tmp_path, monkeypatch):
    """A git repository with a committed results/a.md, as scripts/_output.py's ROOT."""
    if shutil.which("git") is None:
        pytest.skip("no git")
    out = _module("_output")
    root = tmp_path / "repo"
    (root / "results").mkdir(parents=True)
    (root / "results" / "a.md").write_text("committed\n")
    (root / "notes.md").write_text("committed too, but not a results file\n")
    env = ["-c", "user.name=t", "-c", "user.email=t@t", "-c", "commit.gpgsign=false"]
    subprocess.run(["git", "init", "-q", str(root)], check=True)
    subprocess.run(["git", *env, "-C", str(root), "add", "."], check=True)
    subprocess.run(["git", *env, "-C", str(root), "commit", "-qm", "x"], check=True)
    monkeypatch.setattr(out, "ROOT", root)
    return out, root


def test_committed_only_for_unchanged_tracked_results_files(repo):
    out, root = repo
    a = root / "results" / "a.md"
    assert out.committed(a)
    assert not out.committed(root / "notes.md")            # tracked, but not results/ or docs/
    (root / "results" / "b.md").write_text("untracked\n")
    assert not out.committed(root / "results" / "b.md")
    a.write_text("changed since the commit\n")
    assert not out.committed(a)
    assert not out.committed(root / "results" / "missing.md")


def test_check_output_refuses_an_existing_file_without_overwrite(repo, tmp_path, capsys):
    out, root = repo
    mine = tmp_path / "mine.md"
    mine.write_text("the user's\n")
    with pytest.raises(SystemExit) as exc:
        out.check_output(mine, "--out", overwrite=False)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith(f"--out: {mine} exists; pass --overwrite to replace it")
    assert "\n" not in err
    assert out.check_output(mine, "--out", overwrite=True) == mine
    assert out.check_output(root / "results" / "a.md", "--out", overwrite=False)
    assert out.check_output(tmp_path / "new" / "x.md", "--out", overwrite=False)
    assert mine.read_text() == "the user's\n"


def test_check_outputs_refuses_a_folder_and_one_file_twice(repo, tmp_path, capsys):
    out, _ = repo
    with pytest.raises(SystemExit):
        out.check_outputs({"--out": tmp_path}, overwrite=True)
    assert f"--out: {tmp_path} is a directory" in capsys.readouterr().err
    f = tmp_path / "r.md"
    with pytest.raises(SystemExit):
        out.check_outputs({"--out": f, "--json": f, "--dump": None}, overwrite=True)
    assert "--json: the same file as --out" in capsys.readouterr().err
    out.check_outputs({"--out": f, "--json": tmp_path / "r.json", "--dump": None},
                      overwrite=False)


def test_read_json_errors_are_one_line(tmp_path, capsys):
    args = _module("_args")
    cases = {"missing.json": "cannot read", "text.json": "is not JSON",
             "list.json": "is not a JSON object", "other.json": "has no 'rows'"}
    (tmp_path / "text.json").write_text("not json")
    (tmp_path / "list.json").write_text("[1]")
    (tmp_path / "other.json").write_text(json.dumps({"x": 1}))
    for name, words in cases.items():
        with pytest.raises(SystemExit) as exc:
            args.read_json(tmp_path / name, "--from-json", ("rows",))
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip()
        assert words in err and "--from-json" in err and "\n" not in err, err
    (tmp_path / "ok.json").write_text(json.dumps({"rows": []}))
    assert args.read_json(tmp_path / "ok.json", "--from-json", ("rows",)) == {"rows": []}


# Every script with output files, and how to point them at one file.
OUTPUT_ARGS = {name: ["--out", "{f}"] for name in (
    "baseline_readings", "bench", "chatter", "compile_time", "deadlock_compare", "digests",
    "episode_wall", "formations_3d", "guarantee_line", "hard_suite", "overhead", "quad_results",
    "reproduce_cars", "safety_joint", "scenes_table", "shake", "soak", "solver_runs",
    "stretch_check", "table_3d", "verify_exact", "media")}
OUTPUT_ARGS["readme_frame"] = ["--out", "{png}"]
OUTPUT_ARGS["robustness"] = ["--out-dir", "{dir}"]
OUTPUT_ARGS["reproduce_table"] = ["--results", "{dir}"]
OUTPUT_ARGS["deadlock_json"] = ["--json", "{f}"]
OUTPUT_ARGS["hard_suite_json"] = ["--json", "{f}"]


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(OUTPUT_ARGS))
def test_script_keeps_a_users_file(name, tmp_path):
    """Pointed at an existing file of the user's, the script stops at once
    with one line, status 2, and the file unchanged."""
    script = {"deadlock_json": "deadlock_compare", "hard_suite_json": "hard_suite"}.get(name, name)
    f, png, d = tmp_path / "mine.md", tmp_path / "mine.png", tmp_path / "dir"
    d.mkdir()
    for p in (f, png, d / "robustness.md", d / "table.md"):
        p.write_bytes(b"the user's\n")
    args = [a.format(f=f, png=png, dir=d) for a in OUTPUT_ARGS[name]]
    if name in ("deadlock_json", "hard_suite_json"):
        args += ["--out", str(tmp_path / "new.md")]
    r = subprocess.run([sys.executable, str(SCRIPTS / f"{script}.py"), *args],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "exists; pass --overwrite to replace it" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    for p in (f, png, d / "robustness.md", d / "table.md"):
        assert p.read_bytes() == b"the user's\n"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["dir", "mine.md", "mine.png"]


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(p.stem for p in SCRIPTS.glob("[a-z]*.py")))
def test_script_help(script):
    r = subprocess.run([sys.executable, str(SCRIPTS / f"{script}.py"), "--help"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.startswith("usage:"), r.stderr


def test_argument_types_and_recorded_command(monkeypatch):
    import argparse

    args = _module("_args")
    assert args.command_line("/x/scripts/bench.py", ["--out", "a b.md", "--overwrite",
                                                    'p="q"']) \
        == "python scripts/bench.py --out 'a b.md' 'p=\"q\"'"
    monkeypatch.setattr(sys, "argv", ["scripts/soak.py", "--runs", "3"])
    assert args.command_line("soak.py") == "python scripts/soak.py --runs 3"
    assert args.nonnegative_int("0") == 0 and args.positive_int("2") == 2
    assert args.nonnegative_float("8") == 8.0
    for fn, text in ((args.positive_int, "0"), (args.nonnegative_int, "-1"),
                     (args.nonnegative_float, "-1"), (args.nonnegative_float, "nan"),
                     (args.scene_stem, "no_such_scene"), (args.scene_file, "no/such.toml")):
        with pytest.raises(argparse.ArgumentTypeError):
            fn(text)
    assert args.scene_stem("circle12") == "circle12"
    assert args.scene_file("scenes/circle12.toml") == str(ROOT / "scenes" / "circle12.toml")
