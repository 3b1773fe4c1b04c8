"""numpy's huge-page advice is off while a scene loads (scene/pages.py) and left as the
caller had it after a load or a failed load."""
import pytest

from conftest import load_both_ways
from clraster.scene import pages, vrml, vrml_parse

WORLD = "#VRML V1.0 ascii\nSeparator { Material { diffuseColor 1 0 0 } Cube { } }\n"

pytestmark = pytest.mark.skipif(pages._get_madvise_hugepage is None,
                                reason="this numpy gives no huge-page advice")


@pytest.fixture
def advice_state():
    was = pages._get_madvise_hugepage()
    yield
    pages._set_madvise_hugepage(was)


@pytest.mark.parametrize("advising", [True, False])
@pytest.mark.parametrize("text", [WORLD, "#VRML V1.0 ascii\nSeparator { Cube { }\n"])
def test_load_turns_the_advice_off_and_leaves_it_as_it_was(advice_state, monkeypatch,
                                                             tmp_path, advising, text):
    pages._set_madvise_hugepage(advising)
    seen = []
    parse_text = vrml_parse.parse_text

    def watched(*args):
        seen.append(pages._get_madvise_hugepage())
        return parse_text(*args)

    monkeypatch.setattr(vrml, "parse_text", watched)
    for _ in load_both_ways(tmp_path / "w.wrl", text):
        assert pages._get_madvise_hugepage() == advising
    assert seen == [False, False]
