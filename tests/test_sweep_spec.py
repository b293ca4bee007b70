"""Sweep specs: the grid, run keys and tags, and loading a run's scene."""

from pathlib import Path

from mjcbf.experiments import RunSpec, default_tag, grid

SCENE = str(Path(__file__).resolve().parents[1] / "scenes" / "circle{n}.toml")


def test_grid_and_keys():
    specs = grid(["cbfvo", "vo"], [2, 4], range(3), scene=SCENE)
    assert len(specs) == 12 and len({s.key for s in specs}) == 12
    assert specs[0].key == "default/cbfvo/n02-s000"
    assert Path(specs[0].scene).is_absolute()
    assert default_tag(["timestep=0.01"]) != default_tag(["timestep=0.02"])
    assert default_tag([]) == "default"
    sc = specs[-1].load()
    assert sc.n_agents == 4 and sc.seed == 2 and sc.method == "vo"
    built_in = RunSpec("vo", 3, 1).load()
    assert built_in.n_agents == 3


def test_spec_round_trips_through_its_document():
    spec = RunSpec("vo", 4, 2, SCENE, ("duration=3",), "t")
    doc = spec.to_dict()
    assert doc["overrides"] == ["duration=3"]
    assert RunSpec.from_dict(doc) == spec
