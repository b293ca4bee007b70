"""The numbers the docs quote from ``results/`` files equal those files' numbers
(``scripts/doc_figures.py``; reads text only, simulates nothing)."""

from __future__ import annotations

import importlib.util
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _load():
    spec = importlib.util.spec_from_file_location("doc_figures", ROOT / "scripts" / "doc_figures.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


doc_figures = _load()


def test_every_quoted_figure_equals_its_results_file():
    problems = doc_figures.run("check")
    assert not problems, "\n".join(problems)


def test_figures_cover_the_readme_and_every_results_doc():
    docs = {f.doc for f in doc_figures.FIGURES}
    for doc in ("README.md", "docs/safety.md", "docs/baselines.md", "docs/vehicles.md",
                "docs/scale.md", "docs/obstacles.md", "docs/rendering.md"):
        assert doc in docs, doc
    for f in doc_figures.FIGURES:
        assert (ROOT / f.source).is_file(), f.source
        assert f.source.startswith("results/")


def test_a_stale_figure_is_reported_and_rewritten(tmp_path):
    fig = next(f for f in doc_figures.FIGURES if f.doc == "docs/safety.md" and "commit" in f.text)
    (tmp_path / "docs").mkdir()
    shutil.copy(ROOT / fig.doc, tmp_path / fig.doc)
    text = (tmp_path / fig.doc).read_text()
    m = fig.pattern().search(text)
    (tmp_path / fig.doc).write_text(text[:m.start(1)] + "999" + text[m.end(1):])

    problems = doc_figures.run("check", [fig], root=tmp_path)
    assert len(problems) == 1 and "'999'" in problems[0]
    doc_figures.run("write", [fig], root=tmp_path)
    assert (tmp_path / fig.doc).read_text() == text
    assert doc_figures.run("check", [fig], root=tmp_path) == []


def test_a_snippet_missing_from_its_doc_is_reported(tmp_path):
    fig = doc_figures.Figure("README.md", "no such sentence {} here", "results/bench.md",
                             (doc_figures.Match(r"N = 1000: ([\d.]+)x wall"),))
    problems = doc_figures.run("check", [fig])
    assert len(problems) == 1 and "found 0 times" in problems[0]


def test_value_formats():
    f = doc_figures.fmt_value
    assert f("64.1", "r0") == "64" and f("0.80", "r1") == "0.8" and f("15.00", ".1f") == "15.0"
    assert f("285.4", "s2") == "290" and f("1.19", "s2") == "1.2" and f("17.41", None) == "17.41"
