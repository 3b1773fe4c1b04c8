"""The cyclic garbage collector is paused while a scene loads (scene/collector.py) and left
as the caller had it: enabled again after a load, a failed load or a parse, still disabled
when the caller had disabled it; and the node tree of a load is freed before it runs."""
import gc
import pytest

from conftest import load_both_ways
from clraster.scene import vrml, vrml_parse
from clraster.scene.warnings_log import WarningLog

WORLD = "#VRML V1.0 ascii\nSeparator { Material { diffuseColor 1 0 0 } Cube { } }\n"


@pytest.fixture
def collector_state():
    was = gc.isenabled()
    yield
    (gc.enable if was else gc.disable)()


@pytest.mark.parametrize("enabled", [True, False])
@pytest.mark.parametrize("text", [WORLD, "#VRML V1.0 ascii\nSeparator { Cube { }\n"])
def test_load_leaves_the_collector_as_it_was(collector_state, tmp_path, enabled, text):
    (gc.enable if enabled else gc.disable)()
    for _ in load_both_ways(tmp_path / "w.wrl", text):
        assert gc.isenabled() == enabled


def test_parse_alone_leaves_the_collector_as_it_was(collector_state):
    gc.enable()
    vrml_parse.parse_text(WORLD, "w.wrl", WarningLog())
    assert gc.isenabled()


def live_nodes():
    return sum(isinstance(o, vrml_parse.Node) for o in gc.get_objects())


def test_node_tree_is_freed_before_the_load_returns(collector_state):
    """The load drops its tree while the collector is paused: none of its nodes is left
    for the collector's next pass (the tree holds no cycles; reference counting frees
    it), with the collector kept off here so that it could not have collected them."""
    gc.collect()
    gc.disable()
    before = live_nodes()
    scene = vrml.loads(WORLD + "Separator { " * 50 + "Cube { }" + " }" * 50 + "\n")
    assert scene.n_triangles == 24
    assert live_nodes() == before
