"""The real worlds load to the arrays pinned in tests/data/world_arrays.json.

The hash covers every array of the Scene, its materials, lights, cameras and texture
pixels.  A change that alters a world on purpose (a fix for odd input) re-pins it with
``CLRASTER_REPIN=1 python -m pytest tests/test_world_arrays.py`` and says why in its commit.
The pins are taken with the ``text`` extra installed (AsciiText drawn); without it the worlds
that hold AsciiText are left out of the comparison."""
import hashlib
import json
import os

import numpy as np
import pytest

import clraster
from clraster.scene import text
from conftest import SHARED_VRML, ROOT

PINS = ROOT / "tests" / "data" / "world_arrays.json"
ARRAYS = ("positions", "normals", "triangles", "triangle_material", "vertex_material",
          "triangle_cull", "uv", "triangle_texture", "triangle_lights")
#: hashed too for the worlds that hold lines or points (the others keep their pins)
LINE_ARRAYS = ("lines", "line_material", "line_lit", "line_lights", "points",
               "point_material", "point_lit", "point_lights")


def world_files():
    if not SHARED_VRML.is_dir():
        return []
    return sorted(p for p in SHARED_VRML.rglob("*") if p.is_file()
                  and (p.name.endswith((".wrl", ".wrl.gz", ".wrz"))))


def scene_digest(scene):
    """sha256 of everything a Scene holds that a render reads."""
    h = hashlib.sha256()
    names = ARRAYS + (LINE_ARRAYS if scene.n_lines or scene.n_points else ())
    for name in names:
        a = getattr(scene, name)
        h.update(name.encode())
        if a is None:
            h.update(b"none")
            continue
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    for group in (scene.materials, scene.lights, scene.cameras):
        h.update(repr(list(group)).encode())
    for tex in scene.textures:
        h.update(np.ascontiguousarray(tex.image).tobytes())
        h.update(repr((tex.wrap_s, tex.wrap_t, tex.components)).encode())
    return h.hexdigest()


def outcome(path):
    try:
        s = clraster.load(path)
    except clraster.ClrasterError as exc:
        return {"error": type(exc).__name__}
    return {"sha256": scene_digest(s), "triangles": int(s.n_triangles)}


def _needs_text_extra(path):
    """Whether a world's AsciiText went undrawn for want of the text extra."""
    try:
        return any("'text' extra" in w for w in clraster.load(path).warnings)
    except clraster.ClrasterError:
        return False


def test_worlds_load_to_pinned_arrays():
    files = world_files()
    if not files:
        pytest.skip(f"no real-world VRML files at {SHARED_VRML}")
    got = {str(p.relative_to(SHARED_VRML)): outcome(p) for p in files}
    if text.unavailable() is not None:
        if os.environ.get("CLRASTER_REPIN"):
            pytest.fail(f"re-pin with the 'text' extra installed: {text.unavailable()}")
        got = {k: v for k, v in got.items() if not _needs_text_extra(SHARED_VRML / k)}
    if os.environ.get("CLRASTER_REPIN"):
        PINS.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
        pytest.skip("re-pinned")
    pinned = json.loads(PINS.read_text())
    changed = sorted(k for k in pinned if k in got and got[k] != pinned[k])
    assert not changed, f"worlds whose arrays changed: {changed}"
