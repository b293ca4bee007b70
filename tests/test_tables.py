"""Typed scene tables (mjcbf.tables): defaults, validation, round trips, and a
run directory of a scene with every table reloading as the same scene."""

import json
from dataclasses import FrozenInstanceError

import numpy as np
import pytest

import mjcbf
from mjcbf.errors import MjcbfError, SceneError
from mjcbf.fields import Fields
from mjcbf.scenefile import load_scene
from mjcbf.tables import TABLES
from mjcbf.tables.base import Table
from mjcbf.tables.record import record_settings

BUILT_IN = ["deadlock", "perturbation", "record", "sampling"]

# One non-default value of every key of every built-in table.
EVERY_TABLE = {
    "record": {"every": 2, "dtype": "float32", "clearance_every": 3},
    "deadlock": {"enabled": True, "stall_speed": 0.2, "stall_time": 1.0, "hold_time": 1.0,
                 "angle": 0.4, "direction": "random", "jitter": 0.1, "alternate": False,
                 "growth": 1.5, "max_hold": 6.0, "scheme": "right_hand", "trigger": "progress",
                 "stall_progress": 0.2, "waypoint_distance": 1.5, "waypoint_angle": 1.0,
                 "waypoint_timeout": 3.0, "yield_distance": 2.5, "yield_margin": 0.1,
                 "yield_moving": True, "yield_room": False},
    "perturbation": {"position_noise": 0.01, "velocity_noise": 0.02, "delay_steps": 1,
                     "disturbance_force": 0.1, "mass_scale": 1.2, "seed": 5},
    "sampling": {"samples": 20, "k_tp": 3.0, "k_vd": 0.5, "c1": 2.0, "c2": 0.5,
                 "min_clearance": 0.02, "min_pass_time": 0.002, "overlap": "approaching",
                 "combine": "max"},
}


def _doc(**tables):
    return {"name": "tables", "timestep": 0.05, "duration": 0.2,
            "agents": [{"position": [-2.0, 0.0], "goal": [2.0, 0.0]},
                       {"position": [2.0, 0.5], "goal": [-2.0, 0.5]}], **tables}


def test_registry_lists_the_built_in_tables():
    assert set(BUILT_IN) <= set(TABLES.names())


@pytest.mark.parametrize("name", BUILT_IN)
def test_defaults_round_trip_and_are_json(name):
    cls = TABLES.get(name)
    assert issubclass(cls, Table)
    default = cls()
    doc = default.to_document()
    json.dumps(doc)
    assert cls.from_fields(Fields(doc, name, "<t>")) == default
    assert cls.from_fields(Fields({}, name, "<t>")) == default
    full = cls.from_fields(Fields(EVERY_TABLE[name], name, "<t>"))
    assert full.to_document() == EVERY_TABLE[name]
    with pytest.raises(FrozenInstanceError):
        setattr(full, next(iter(EVERY_TABLE[name])), None)


@pytest.mark.parametrize("name", BUILT_IN)
def test_unknown_keys_are_one_line_errors(name):
    with pytest.raises(SceneError, match=rf"^<scene>: {name}\.zz: unknown key$"):
        load_scene(_doc(**{name: {"zz": 1}}))


def test_scene_table_gives_the_instance_or_the_defaults():
    scene = load_scene(_doc(record={"every": 4}))
    assert scene.table("record") is scene.tables["record"]
    assert scene.table("record").every == 4
    assert set(scene.tables) == {"record"}
    assert scene.table("sampling") == TABLES.get("sampling")()
    assert record_settings(scene)[0] == 4
    assert record_settings(load_scene(_doc())) == (1, np.float64, 1)
    with pytest.raises(MjcbfError, match="unknown scene table 'nope'"):
        scene.table("nope")


def test_a_run_of_a_scene_with_every_table_writes_and_reloads(tmp_path):
    """write_run used to fail on [sampling] (a dataclass in the scene document)."""
    scene = load_scene(_doc(method="vo", **EVERY_TABLE))
    assert set(scene.tables) == set(EVERY_TABLE)
    result = mjcbf.run(scene)
    out = mjcbf.write_run(result, scene, tmp_path / "run")
    doc = json.loads((out / "scene.json").read_text())
    for name, table in EVERY_TABLE.items():
        assert doc[name] == table
    again = load_scene(out / "scene.json")
    assert doc["provenance"]["mjcbf"] == mjcbf.__version__
    assert {k: v for k, v in again.tables.items() if k != "provenance"} == scene.tables
    assert again.agents == scene.agents and again.params == scene.params


def test_provenance_numerics_round_trip_and_bad_values_are_one_line_errors(tmp_path):
    """A saved run's provenance keeps its numerics (the CPU and code paths),
    and a malformed numerics table is refused naming the key."""
    scene = load_scene("scenes/circle2.toml", overrides=["duration=0.5"])
    out = mjcbf.write_run(mjcbf.run(scene), scene, tmp_path / "run")
    again = load_scene(out / "scene.json")
    prov = again.table("provenance")
    assert set(prov.numerics) == {"mode", "cpu", "numpy_loop", "blas_core", "piqp_build",
                                  "numba_cpu"}
    assert prov.to_document()["numerics"] == dict(prov.numerics)
    with pytest.raises(SceneError, match=r"provenance\.numerics: must be a table of name = string"):
        load_scene(_doc(provenance={"numerics": {"cpu": 3}}))
