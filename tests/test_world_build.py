"""The scene's MJCF is the same whether agents are attached with PyMJCF's
recursive revision counter or with mjcbf.mjcf_append.append_only; worlds of
an equal scene reuse its composed text (mjcbf.scene_xml)."""

import contextlib

import pytest

from mjcbf import world as world_mod
from mjcbf.mjcf_append import append_only
from mjcbf.scenefile import load_scene


@pytest.mark.parametrize("name", ["circle12", "cars4", "ackermann4", "quad4", "sphere16",
                                  "pillars", "passive_cross", "hard/mixed_cars_discs"])
def test_append_only_builds_the_same_xml(name, monkeypatch):
    scene = load_scene(f"scenes/{name}.toml")
    fast = world_mod.build_mjcf(scene)
    monkeypatch.setattr(world_mod, "append_only", lambda root: contextlib.nullcontext())
    plain = world_mod.build_mjcf(scene)
    assert fast.to_xml_string() == plain.to_xml_string()
    assert [a.full_identifier for a in fast.find_all("actuator")] == \
        [a.full_identifier for a in plain.find_all("actuator")]


def test_append_only_restores_the_scope_and_invalidates_caches():
    from dm_control import mjcf

    root = mjcf.RootElement(model="m")
    child = mjcf.RootElement(model="a")
    body = child.worldbody.add("body", name="b")
    assert body.full_identifier == "b"          # cached before the attach
    scope = root.namescope
    with append_only(root):
        assert "increment_revision" in vars(scope)
        root.worldbody.attach(child)
    assert "increment_revision" not in vars(scope)
    assert body.full_identifier == "a/b"        # the cache was invalidated
    with pytest.raises(RuntimeError):
        with append_only(root):
            raise RuntimeError("boom")
    assert "increment_revision" not in vars(scope)


def test_an_equal_scene_reuses_the_composed_xml_and_compiles_the_same_model(monkeypatch):
    """mjcbf.scene_xml: a second World of an equal scene takes the cached text
    (PyMJCF is not run again) and compiles the same model; another scene does
    not hit the cache; mjcf_root is composed on first read, the same text."""
    from mjcbf import scene_xml

    scene_xml.clear()
    a = load_scene("scenes/circle4.toml")
    w1 = world_mod.World(a)
    calls = []
    original = world_mod.build_mjcf

    def counting(*args, **kw):
        calls.append(1)
        return original(*args, **kw)

    monkeypatch.setattr(world_mod, "build_mjcf", counting)
    w2 = world_mod.World(load_scene("scenes/circle4.toml"))
    assert calls == []
    assert w1.model.nbody == w2.model.nbody and w1.model.ngeom == w2.model.ngeom
    assert (w1.model.geom_size == w2.model.geom_size).all()
    world_mod.World(load_scene("scenes/circle8.toml"))
    assert calls == [1]
    assert w2.mjcf_root.to_xml_string() == original(a).to_xml_string()
