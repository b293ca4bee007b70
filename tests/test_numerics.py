"""``MJCBF_NUMERICS``: the portable mode pins PIQP's, OpenBLAS's and numpy's
code paths to their AVX2 ones, so that runs agree to the bit across x86-64
CPUs (mjcbf/numerics.py). Checked here against digests made in that mode
(results/digests.json, made in it, which equal an AMD EPYC's native ones)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from mjcbf import numerics
from mjcbf.errors import MjcbfError

ROOT = Path(__file__).resolve().parents[1]
AVX2 = numerics._has_avx2()


def _env(**extra) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("MJCBF_NUMERICS", "MJCBF_NUMERICS_RESTARTED", *numerics.PORTABLE_ENV)}
    env["MUJOCO_GL"] = "egl"
    env.update(extra)
    return env


def test_the_mode_is_native_by_default_and_a_bad_value_is_one_line(monkeypatch):
    monkeypatch.delenv("MJCBF_NUMERICS", raising=False)
    assert numerics.mode() == "native" and numerics.missing() == []
    monkeypatch.setenv("MJCBF_NUMERICS", "fast")
    with pytest.raises(MjcbfError, match=r"^MJCBF_NUMERICS: must be one of native, portable, "
                                         r"got 'fast'$"):
        numerics.mode()


def test_the_portable_mode_without_its_environment_refuses_to_run():
    code = ("import mjcbf\n"
            "try:\n"
            "    mjcbf.run(mjcbf.load_scene('scenes/circle2.toml'))\n"
            "except mjcbf.MjcbfError as e:\n"
            "    print(e)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       env=_env(MJCBF_NUMERICS="portable"))
    out = r.stdout.strip()
    assert r.returncode == 0 and len(out.splitlines()) == 1
    assert out.startswith("MJCBF_NUMERICS=portable: not in effect (OPENBLAS_CORETYPE is not")
    assert "OPENBLAS_CORETYPE=Haswell" in out


@pytest.mark.skipif(not AVX2, reason="the portable mode pins AVX2 code paths")
def test_the_command_restarts_itself_in_the_portable_mode(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "mjcbf", "run", "scenes/circle2.toml", "--out",
                        str(out)], cwd=ROOT, capture_output=True, text=True,
                       env=_env(MJCBF_NUMERICS="portable"))
    assert r.returncode == 0, r.stderr
    num = json.loads((out / "metrics.json").read_text())["provenance"]["numerics"]
    assert num["mode"] == "portable" and num["piqp_build"] == "piqp_python_avx2"
    assert not num["numpy_loop"].startswith(("X86_V4", "AVX512"))
    assert num["blas_core"] in ("Haswell", "unknown")


@pytest.mark.skipif(not AVX2, reason="the portable mode pins AVX2 code paths")
def test_portable_runs_equal_the_reference_digests_to_the_bit(tmp_path):
    """circle12 with PIQP and pillars (boxes, capsules, discs) in the portable
    mode give the digests of results/digests.json, made on an Intel
    Xeon with AVX-512 and equal to an AMD EPYC's native digests: on this
    machine too, whatever its CPU."""
    env = _env(MJCBF_NUMERICS="portable", **numerics.portable_env())
    for case in ("circle12", "pillars"):
        r = subprocess.run([sys.executable, "scripts/digests.py", "--only", case, "--workers",
                            "1", "--out", str(tmp_path / f"{case}.json"), "--compare",
                            "results/digests.json"], cwd=ROOT, capture_output=True,
                           text=True, env=env)
        assert r.returncode == 0 and "changed: 0" in r.stdout, r.stdout + r.stderr


def test_the_portable_reference_equals_the_other_machines_native_digests():
    """results/digests.json (the portable mode on an Intel Xeon with
    AVX-512) and results/digests_amd_epyc.json (the native mode on an AMD
    EPYC, AVX2): every case, every digest the same, on two different CPUs."""
    portable = json.loads((ROOT / "results" / "digests.json").read_text())
    amd = json.loads((ROOT / "results" / "digests_amd_epyc.json").read_text())
    assert portable["_machine"]["mode"] == "portable" and "AMD" in amd["_machine"]["cpu"]
    assert portable["_machine"]["cpu"] != amd["_machine"]["cpu"]
    cases = {k: v for k, v in portable.items() if k != "_machine"}
    assert len(cases) == 42 and cases == {k: v for k, v in amd.items() if k != "_machine"}


def test_numpy_is_told_to_drop_only_the_avx512_loops_a_cpu_has(monkeypatch):
    monkeypatch.setattr(numerics, "_cpu_flags", lambda: frozenset({"avx2", "fma"}))
    assert numerics.portable_env() == {"OPENBLAS_CORETYPE": "Haswell"}
    monkeypatch.setattr(numerics, "_cpu_flags", lambda: frozenset({"avx2", "avx512f"}))
    assert numerics.portable_env() == numerics.PORTABLE_ENV
    monkeypatch.setattr(numerics, "_cpu_flags", lambda: frozenset({"sse4_2"}))
    monkeypatch.setenv("MJCBF_NUMERICS", "portable")
    assert numerics.restart_env() is None
    assert any("no AVX2" in gap for gap in numerics.missing())


def test_a_blas_it_cannot_pin_is_named(monkeypatch):
    monkeypatch.setenv("MJCBF_NUMERICS", "portable")
    monkeypatch.setattr(numerics, "_blas_core", lambda: "unknown")
    assert any("not the OpenBLAS its wheel bundles" in gap for gap in numerics.missing())
