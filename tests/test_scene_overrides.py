"""Scene documents (mjcbf.scenefile.overrides): reading files and ``--set``
overrides."""

import pytest

from mjcbf import SceneError, load_scene
from mjcbf.scenefile import apply_overrides, read_document


def base_doc(**extra):
    doc = {"name": "t", "timestep": 0.05, "duration": 5.0,
           "agents": [{"position": [0.0, -3.0], "goal": [0.0, 3.0], "radius": 0.5}]}
    doc.update(extra)
    return doc


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(SceneError, match="file not found"):
        load_scene(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("name = \n")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(bad)


def test_overrides_parse_toml_values():
    doc = apply_overrides(base_doc(), ["params.alpha_vo=10", "timestep=0.01", "name=x",
                                       "stop_at_goal=false"])
    assert doc["params"]["alpha_vo"] == 10 and doc["timestep"] == 0.01
    assert doc["name"] == "x" and doc["stop_at_goal"] is False
    s = load_scene(base_doc(), overrides=["params.alpha_vo=10"])
    assert s.params.alpha_vo == 10.0


def test_overrides_reject_bad_assignments():
    with pytest.raises(SceneError, match=r"--set: expected key=value, got 'timestep'"):
        apply_overrides(base_doc(), ["timestep"])
    with pytest.raises(SceneError, match=r"--set: bad key in 'a\.\.b=1'"):
        apply_overrides(base_doc(), ["a..b=1"])
    with pytest.raises(SceneError, match=r"name\.x: cannot set a key inside a non-table"):
        apply_overrides(base_doc(), ["name.x=1"])


def test_read_document_reads_toml_and_json(tmp_path):
    (tmp_path / "s.toml").write_text('name = "a"\n')
    (tmp_path / "s.json").write_text('{"name": "b"}')
    assert read_document(tmp_path / "s.toml") == {"name": "a"}
    assert read_document(tmp_path / "s.json") == {"name": "b"}
    with pytest.raises(SceneError, match="is a directory"):
        read_document(tmp_path)


def test_numpy_integers_are_integers_and_a_string_is_not_a_list_of_overrides():
    import numpy as np

    from mjcbf.errors import SceneError

    doc = {"name": "c", "formation": {"kind": "circle", "agents": np.int64(4), "radius": 5.0}}
    assert len(load_scene(doc).agents) == 4
    with pytest.raises(SceneError, match=r"overrides: expected a list of 'key=value' strings"):
        load_scene(doc, overrides="duration=3")
