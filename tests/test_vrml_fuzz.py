"""Property-based: random mutations of valid files load or raise ParseError/SceneError, never
anything else, and never hang."""
import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import clraster
from clraster.scene.vrml import loads
from conftest import SCENES

SEEDS = [p.read_text() for p in sorted(SCENES.glob("*.wrl"))]
TOKENS = ["{", "}", "[", "]", ",", "-1", "DEF x", "USE x", '"', "#", "0x1F", "1e99", "nan",
          "Separator {", "IndexedFaceSet {", "coordIndex [", "point", "Cube {}", "WWWInline {",
          "name \"nothere.wrl\"", "(", "|", ")", "-999999", "TRUE", "fields [ SFFloat a ]"]


@st.composite
def mutated(draw):
    text = draw(st.sampled_from(SEEDS))
    for _ in range(draw(st.integers(1, 6))):
        pos = draw(st.integers(0, len(text)))
        op = draw(st.sampled_from(["delete", "insert", "replace", "truncate"]))
        if op == "delete":
            n = draw(st.integers(1, 20))
            text = text[:pos] + text[pos + n:]
        elif op == "insert":
            text = text[:pos] + " " + draw(st.sampled_from(TOKENS)) + " " + text[pos:]
        elif op == "replace":
            text = text[:pos] + draw(st.text(max_size=5)) + text[pos + 5:]
        else:
            text = text[:max(pos, 20)]
    return text


@settings(max_examples=300, deadline=2000, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutations_load_or_raise_parse_errors(text):
    try:
        s = loads(text, "fuzz.wrl")
    except clraster.SceneError as exc:
        assert str(exc)
        if isinstance(exc, clraster.ParseError):
            assert exc.line >= 1 and exc.column >= 1
        return
    assert np.isfinite(s.positions).all()
    assert s.n_triangles == 0 or s.triangles.max() < s.n_vertices
