"""Parameters split by owner: sections partition Params, validate alone, and
a scene is warned about parameters none of its vehicles reads."""

from __future__ import annotations

import re
import warnings
from dataclasses import fields
from pathlib import Path

import pytest

from mjcbf.errors import ParameterError
from mjcbf.params import SECTIONS, CarModel, CbfVoGains, Limits, Params, PdReference
from mjcbf.scenefile import load_scene
from mjcbf.vehicles import get_vehicle

ROOT = Path(__file__).resolve().parents[1]


def test_the_sections_partition_the_parameters():
    names = [f.name for cls in SECTIONS for f in fields(cls)]
    assert sorted(names) == sorted(Params.names())
    assert len(names) == len(set(names))
    for name in Params.names():
        assert name in {f.name for f in fields(Params.section_of(name))}


def test_a_view_carries_the_values_and_validates_alone():
    p = Params(wheelbase=2.5, alpha_c=4)
    view = p.section(CarModel)
    assert view == CarModel(steer_max=p.steer_max, wheelbase=2.5)
    assert p.section(CbfVoGains).alpha_c == 4.0 and isinstance(p.alpha_c, float)
    with pytest.raises(ParameterError, match=r"^params\.input_sides: must be an integer in \[4, 1024\]"):
        Limits(input_sides=3)
    with pytest.raises(ParameterError, match=r"^params\.v_pref: must be <= v_max"):
        Params(v_pref=3.0, v_max=2.0)
    with pytest.raises(ParameterError, match=r"^params\.nope: unknown parameter"):
        Params.section_of("nope")


def test_vehicles_list_what_they_read():
    assert PdReference in get_vehicle("double_integrator").param_sections
    assert PdReference in get_vehicle("quadrotor").param_sections
    for car in ("bicycle", "ackermann"):
        sections = get_vehicle(car).param_sections
        assert CarModel in sections and PdReference not in sections


def test_a_parameter_no_vehicle_reads_is_warned_once():
    with pytest.warns(UserWarning, match=r"^params\.p_steer: read by the cars' reference law"):
        load_scene("scenes/circle4.toml", overrides=["params.p_steer=0.3"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_scene("scenes/circle4.toml", overrides=["params.p_gain=2.0", "params.alpha_c=5"])


def test_the_architecture_table_matches_the_sections():
    text = (ROOT / "docs" / "architecture.md").read_text()
    rows = dict(re.findall(r"^\| `(\w+)` \| [^|]+ \| ([^|]+) \|$", text, flags=re.M))
    for cls in SECTIONS:
        listed = [x.strip() for x in rows[cls.__name__].split(",")]
        assert listed == [f.name for f in fields(cls)], cls.__name__
    assert set(rows) == {cls.__name__ for cls in SECTIONS}
