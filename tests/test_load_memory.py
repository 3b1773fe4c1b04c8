"""Memory of loading a big mesh: the peak traced while ``clraster.load`` runs stays within
a small multiple of the arrays the Scene keeps.

The peak counts everything the load allocates through Python's allocators, the file's
text and the parsed node fields included, so the bound covers the copies each stage makes
(triangulation, crease normals, vertex sharing, the Scene's own arrays)."""
import tracemalloc

import numpy as np
import pytest

import clraster
from clraster.scene import meshes

#: peak traced memory of a load / bytes of the Scene's arrays
MAX_PEAK_RATIO = 4.0
SCENE_ARRAYS = ("positions", "normals", "triangles", "triangle_material", "vertex_material",
                "triangle_cull", "uv", "triangle_texture", "triangle_lights")
HEADER = "#VRML V1.0 ascii\nSeparator {\n" \
         "  ShapeHints { vertexOrdering COUNTERCLOCKWISE shapeType SOLID creaseAngle 1 }\n"


def write_triangles(path, n_triangles):
    """A sphere of about ``n_triangles`` triangles, one face each, as exporters write it."""
    pos, _, tri = meshes.uv_sphere(*meshes.sphere_rings(n_triangles))
    with open(path, "w") as f:
        f.write(HEADER + "  Material { diffuseColor 0.8 0.5 0.3 }\n  Coordinate3 { point [\n")
        np.savetxt(f, pos, fmt="%.7f", delimiter=" ", newline=",\n")
        f.write("  ] }\n  IndexedFaceSet { coordIndex [\n")
        np.savetxt(f, np.column_stack([tri, np.full(len(tri), -1)]), fmt="%d",
                   delimiter=", ", newline=",\n")
        f.write("  ] }\n}\n")
    return len(tri)


def write_quads(path, n_quads):
    """A torus of about ``n_quads`` 4-corner faces (two triangles each)."""
    pos, quads = meshes.torus_quads(n_quads)
    with open(path, "w") as f:
        f.write(HEADER + "  Coordinate3 { point [\n")
        np.savetxt(f, pos, fmt="%.7f", delimiter=" ", newline=",\n")
        f.write("  ] }\n  IndexedFaceSet { coordIndex [\n")
        np.savetxt(f, np.column_stack([quads, np.full(len(quads), -1)]),
                   fmt="%d", delimiter=", ", newline=",\n")
        f.write("  ] }\n}\n")
    return 2 * len(quads)


def traced_load(path):
    """(scene, peak bytes traced during clraster.load)."""
    tracemalloc.start()
    try:
        scene = clraster.load(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return scene, peak


@pytest.mark.parametrize("shape, write, count", [("triangles", write_triangles, 200_000),
                                                 ("quads", write_quads, 100_000)])
def test_big_mesh_peak_memory_within_bound(tmp_path, shape, write, count):
    path = tmp_path / f"{shape}.wrl"
    n_triangles = write(path, count)
    scene, peak = traced_load(path)
    assert scene.n_triangles == n_triangles
    final = sum(getattr(scene, n).nbytes for n in SCENE_ARRAYS
                if getattr(scene, n) is not None)
    assert peak <= MAX_PEAK_RATIO * final, (
        f"{shape}: peak traced {peak / 1e6:.1f} MB for {final / 1e6:.1f} MB of Scene "
        f"arrays ({peak / final:.2f}x, bound {MAX_PEAK_RATIO}x)")
