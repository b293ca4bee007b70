"""Fuzzed scene files through the CLI: every malformed document ends in one line
``mjcbf: error: ...`` on stderr and exit status 2, without a traceback, before any
simulation, and leaves no output directory (not even a temporary one).

Each example takes a valid base document and breaks it in one way that is
invalid by construction (wrong type, missing key, out-of-range or non-finite
number, unknown key or name, duplicate name, overlapping starts, huge N), or
is arbitrary text. ``--hypothesis-profile=long`` runs ten times as many.
"""

from __future__ import annotations

import copy
import json
import math
import tempfile
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from mjcbf.cli import main
from mjcbf.spec import MAX_AGENTS

LONG = settings.get_current_profile_name() == "long"
EXAMPLES = 5000 if LONG else 500

BASES: list[dict[str, Any]] = [
    {"name": "fuzz", "timestep": 0.05, "duration": 1.0, "seed": 1, "method": "cbfvo",
     "dynamics": "double_integrator",
     "formation": {"kind": "circle", "agents": 3, "radius": 3.0, "agent_radius": 0.4},
     "params": {"alpha_c": 10.0, "v_max": 2.0}},
    {"name": "fuzz", "duration": 1.0,
     "agents": [{"position": [0.0, 0.0], "goal": [3.0, 0.0], "radius": 0.5, "name": "a"},
                {"position": [0.0, 2.0], "goal": [3.0, 2.0], "radius": 0.5, "name": "b",
                 "passive": True, "velocity": [0.5, 0.0]}],
     "obstacles": [{"position": [1.5, -2.0], "radius": 0.5}]},
    {"name": "fuzz", "duration": 1.0,
     "formation": {"kind": "random", "agents": 4, "passive": 1, "region": [8.0, 8.0],
                   "radius_range": [0.3, 0.5]},
     "perturbation": {"position_noise": 0.01, "delay_steps": 1, "mass_scale": 1.1}},
]

# (path, kind) of fields in the bases; kind picks the wrong values and ranges.
FIELDS: list[tuple[tuple, str]] = [
    (("timestep",), "number"), (("duration",), "number"), (("seed",), "int"),
    (("name",), "str"), (("method",), "str"), (("dynamics",), "str"),
    (("stop_at_goal",), "bool"), (("description",), "str"),
    (("formation",), "table"), (("formation", "kind"), "str"),
    (("formation", "agents"), "int"), (("formation", "radius"), "number"),
    (("formation", "agent_radius"), "number"), (("formation", "region"), "vec2"),
    (("formation", "radius_range"), "vec2"), (("formation", "passive"), "int"),
    (("params",), "table"), (("params", "alpha_c"), "number"), (("params", "v_max"), "number"),
    (("agents",), "tables"), (("agents", 0), "table"), (("agents", 0, "position"), "vec2"),
    (("agents", 0, "goal"), "vec2"), (("agents", 0, "radius"), "number"),
    (("agents", 1, "passive"), "bool"), (("agents", 1, "velocity"), "vec2"),
    (("agents", 0, "name"), "str"), (("obstacles",), "tables"),
    (("obstacles", 0, "position"), "vec2"), (("obstacles", 0, "radius"), "number"),
    (("perturbation",), "table"), (("perturbation", "position_noise"), "number"),
    (("perturbation", "delay_steps"), "int"), (("perturbation", "mass_scale"), "number"),
]

REQUIRED = [("formation", "kind"), ("formation", "agents"), ("agents", 0, "position"),
            ("agents", 0, "goal"), ("obstacles", 0, "position"), ("obstacles", 0, "radius")]

# (path, strategy of values outside the valid range)
OUT_OF_RANGE = [
    (("timestep",), st.floats(max_value=0.0, allow_nan=False, allow_infinity=False)
     | st.floats(min_value=1.0001, max_value=1e300)),
    (("duration",), st.floats(max_value=0.0499, allow_nan=False, allow_infinity=False)
     | st.floats(min_value=1.0001e6, max_value=1e300)),
    (("seed",), st.integers(max_value=-1, min_value=-2**63)
     | st.integers(min_value=2**32, max_value=2**63 - 1)),
    (("formation", "agents"), st.integers(min_value=MAX_AGENTS + 1, max_value=2**63 - 1)
     | st.integers(min_value=-2**63, max_value=-1)),
    (("formation", "radius"), st.floats(max_value=0.0, allow_nan=False, allow_infinity=False)),
    (("formation", "agent_radius"), st.floats(max_value=0.0, allow_nan=False,
                                              allow_infinity=False)),
    (("formation", "passive"), st.integers(min_value=MAX_AGENTS + 1, max_value=2**63 - 1)),
    (("agents", 0, "radius"), st.floats(max_value=0.0, allow_nan=False, allow_infinity=False)
     | st.floats(min_value=1001.0, max_value=1e300)),
    (("obstacles", 0, "radius"), st.floats(max_value=0.0, allow_nan=False,
                                           allow_infinity=False)),
    (("params", "alpha_c"), st.floats(max_value=0.0, allow_nan=False, allow_infinity=False)),
    (("params", "v_pref"), st.floats(min_value=2.0001, max_value=1e300)),
    (("params", "inflation"), st.floats(max_value=-1e-9, allow_nan=False,
                                        allow_infinity=False)),
    (("params", "input_sides"), st.integers(max_value=3, min_value=-2**63)),
    (("perturbation", "position_noise"), st.floats(max_value=-1e-12, allow_nan=False,
                                                   allow_infinity=False)),
    (("perturbation", "delay_steps"), st.integers(max_value=-1, min_value=-2**63)
     | st.integers(min_value=10_001, max_value=2**63 - 1)),
    (("perturbation", "mass_scale"), st.floats(max_value=0.0, allow_nan=False,
                                               allow_infinity=False)),
]
NUMBERS = [p for p, k in FIELDS if k == "number"] + [("params", "k_u"),
                                                      ("perturbation", "velocity_noise"),
                                                      ("agents", 0, "position", 0),
                                                      ("obstacles", 0, "position", 1)]


def wrong_value(kind: str) -> st.SearchStrategy:
    """Values that are never valid for a field of this kind."""
    text = st.text(max_size=8)
    num = st.floats(allow_nan=False, allow_infinity=False) | st.integers(-10**6, 10**6)
    table = st.dictionaries(st.sampled_from(["x", "y"]), st.integers(), max_size=2)
    by_kind = {
        "number": text | st.booleans() | st.lists(num, max_size=3) | table,
        "int": text | st.booleans() | st.lists(num, max_size=3) | table
        | st.floats(allow_nan=False, allow_infinity=False).filter(lambda x: not x.is_integer()),
        "str": num | st.booleans() | st.lists(text, max_size=2) | table,
        "bool": num | text | st.lists(st.booleans(), max_size=2),
        "vec2": num | text | st.lists(num, min_size=3, max_size=4) | st.lists(num, max_size=1)
        | st.tuples(text, num).map(list) | table,
        "table": num | text | st.booleans() | st.lists(num, min_size=1, max_size=2),
        "tables": num | text | st.booleans() | st.lists(num, min_size=1, max_size=2) | table,
    }
    return by_kind[kind]


def _get(doc: Any, path: tuple) -> Any:
    for k in path:
        doc = doc[k]
    return doc


def _has(doc: Any, path: tuple) -> bool:
    try:
        _get(doc, path)
        return True
    except (KeyError, IndexError, TypeError):
        return False


def _set(doc: Any, path: tuple, value: Any) -> None:
    _get(doc, path[:-1])[path[-1]] = value


@st.composite
def malformed(draw) -> str:
    """TOML text of a malformed scene document."""
    mode = draw(st.sampled_from(["type", "missing", "range", "nonfinite", "unknown_key",
                                 "unknown_name", "duplicate", "overlap", "no_agents",
                                 "huge_random", "huge_circle", "text"]))
    event(mode)
    if mode == "text":
        return draw(st.text(max_size=200))
    if mode in ("duplicate", "overlap"):
        doc = copy.deepcopy(BASES[1])
        if mode == "duplicate":
            doc["agents"][1]["name"] = doc["agents"][0]["name"]
        else:
            off = draw(st.floats(min_value=-0.99, max_value=0.99))
            doc["agents"][1]["position"] = [doc["agents"][0]["position"][0] + off, 0.0]
        return to_toml(doc)
    if mode == "huge_random":
        doc = copy.deepcopy(BASES[2])
        doc["formation"]["agents"] = draw(st.integers(min_value=2000, max_value=2**63 - 1))
        return to_toml(doc)
    if mode == "huge_circle":
        # Within MAX_AGENTS but impossible: thousands of discs on a 3 m circle overlap.
        doc = copy.deepcopy(BASES[0])
        doc["formation"]["agents"] = draw(st.integers(min_value=1000, max_value=5000))
        return to_toml(doc)
    if mode == "no_agents":
        doc = {k: v for k, v in BASES[1].items() if k != "agents"}
        return to_toml(doc)
    candidates = {
        "type": [(p, k) for p, k in FIELDS],
        "missing": [(p, None) for p in REQUIRED],
        "range": [(p, s) for p, s in OUT_OF_RANGE],
        "nonfinite": [(p, None) for p in NUMBERS],
        "unknown_key": [((), None), (("formation",), None), (("agents", 0), None),
                        (("params",), None), (("perturbation",), None),
                        (("obstacles", 0), None)],
        "unknown_name": [(("method",), None), (("dynamics",), None),
                         (("formation", "kind"), None), (("obstacles", 0, "shape"), None),
                         (("agents", 0, "dynamics"), None)],
    }[mode]
    path, extra = draw(st.sampled_from(candidates))
    # Any base where the parent of ``path`` exists (params / perturbation may be added).
    options = []
    for base in BASES:
        doc = copy.deepcopy(base)
        if path and path[0] in ("params", "perturbation"):
            doc.setdefault(path[0], {})
        need = path if mode in ("missing", "unknown_key") else path[:-1]
        if _has(doc, need):
            options.append(doc)
    doc = draw(st.sampled_from(options))
    if mode == "type":
        _set(doc, path, draw(wrong_value(extra)))
    elif mode == "missing":
        del _get(doc, path[:-1])[path[-1]]
    elif mode == "range":
        _set(doc, path, draw(extra))
    elif mode == "nonfinite":
        # Params accept +inf for gains and limits (see test_params_reject_infinite_gains).
        values = [math.nan, -math.inf] if path[0] == "params" else [math.nan, math.inf,
                                                                    -math.inf]
        value = draw(st.sampled_from(values))
        _set(doc, path, value)
    elif mode == "unknown_key":
        key = draw(st.text(alphabet="abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=12)
                   .map(lambda s: "zz_" + s))
        target = _get(doc, path) if path else doc
        target[key] = draw(st.integers(0, 5) | st.text(max_size=4))
    elif mode == "unknown_name":
        _set(doc, path, draw(st.text(max_size=10).map(lambda s: "no-such-" + s)))
    return to_toml(doc)


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}"
                               for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    """TOML text of a document: one ``key = inline-value`` line per top-level key."""
    return "\n".join(f"{json.dumps(str(k))} = {_toml_value(v)}" for k, v in doc.items()) + "\n"


def test_the_bases_are_valid():
    import mjcbf  # noqa: F401
    from mjcbf.scenefile import load_scene

    for base in BASES:
        text = to_toml(base)
        import tomllib

        assert tomllib.loads(text) == base
        load_scene(base)


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(text=malformed())
def test_malformed_scene_files_end_in_one_line_error(text, capsys):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scene.toml"
        path.write_bytes(text.encode("utf-8", errors="replace"))
        out = Path(tmp) / "runs" / "out"
        capsys.readouterr()
        rc = main(["run", str(path), "--out", str(out), "--quiet"])
        captured = capsys.readouterr()
        err = captured.err
        assert rc == 2, (text, err)
        assert "Traceback" not in err
        lines = err.strip("\n").split("\n")
        assert len(lines) == 1 and lines[0].startswith("mjcbf: error: "), err
        assert not out.exists()
        assert not (Path(tmp) / "runs").exists() or not any((Path(tmp) / "runs").iterdir())


def test_params_reject_infinite_gains(tmp_path, capsys):
    doc = copy.deepcopy(BASES[0])
    doc["params"]["alpha_c"] = math.inf
    path = tmp_path / "scene.toml"
    path.write_text(to_toml(doc))
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
