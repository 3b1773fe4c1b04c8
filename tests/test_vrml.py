import gzip

import numpy as np
import pytest

import clraster
from clraster.scene.vrml import loads
from conftest import SCENES

HEADER = "#VRML V1.0 ascii\n"


def test_course_sample():
    s = clraster.load(SCENES / "course_sample.wrl")
    assert s.n_triangles == 3
    assert s.materials[0].diffuse == (1.0, 1.0, 0.0)
    assert not s.triangle_cull.any()
    assert s.warnings == []


def test_wrong_header_names_version():
    with pytest.raises(clraster.SceneError, match="V2.0"):
        loads("#VRML V2.0 utf8\nShape {}\n", "x.wrl")
    with pytest.raises(clraster.SceneError, match="not a VRML 1.0 file"):
        loads("hello\n", "x.wrl")


def test_errors_name_file_line_and_column():
    with pytest.raises(clraster.SceneError, match=r"x\.wrl:3:\d+: .*'bogus'"):
        loads(HEADER + "Coordinate3 {\n point [ 0 0 0, bogus ] }\n", "x.wrl")
    with pytest.raises(clraster.SceneError, match="never closed|end of file"):
        loads(HEADER + "Separator {\n Material { }\n", "x.wrl")
    with pytest.raises(clraster.SceneError, match="unknown name 'Nope'"):
        loads(HEADER + "Separator { USE Nope }\n", "x.wrl")


def test_unknown_nodes_and_fields_warn_once():
    s = loads(HEADER + """
        Separator {
          Fog { color 1 1 1 visibilityRange 3 }
          Fog { color 1 1 1 }
          Material { diffuseColor 1 0 0 myExporterField 3 4 }
          Coordinate3 { point [0 0 0, 1 0 0, 0 1 0] }
          IndexedFaceSet { coordIndex [0, 1, 2] }
        }""", "x.wrl")
    assert s.n_triangles == 1
    assert sum("Fog" in w for w in s.warnings) == 1
    assert sum("myExporterField" in w for w in s.warnings) == 1
    assert s.materials[s.triangle_material[0]].diffuse == (1.0, 0.0, 0.0)


def test_per_face_materials_fans_and_shape_hints():
    s = loads(HEADER + """
        ShapeHints { vertexOrdering CLOCKWISE shapeType SOLID creaseAngle 0 }
        Material { diffuseColor [1 0 0, 0 1 0] }
        MaterialBinding { value PER_FACE }
        Coordinate3 { point [0 0 0, 1 0 0, 1 1 0, 0 1 0, 2 0 0] }
        IndexedFaceSet { coordIndex [0, 3, 2, 1, -1, 1, 2, 4] }""", "x.wrl")
    assert s.n_triangles == 3                      # quad fanned into two, plus one
    d = [s.materials[m].diffuse for m in s.triangle_material]
    assert d == [(1.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
    assert s.triangle_cull.all()
    # CLOCKWISE: flipped to CCW, so the quad's normals point to +Z
    p = s.positions[s.triangles]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert (n[:2, 2] > 0).all()


def test_crease_angle_smooth_and_sharp():
    cube = HEADER + """
        ShapeHints { creaseAngle %s }
        Coordinate3 { point [0 0 0, 1 0 0, 1 1 0, 0 1 0, 0 0 1, 1 0 1, 1 1 1, 0 1 1] }
        IndexedFaceSet { coordIndex [0 3 2 1 -1 4 5 6 7 -1 0 1 5 4 -1 2 3 7 6 -1
                                     1 2 6 5 -1 0 4 7 3 -1] }"""
    sharp = loads(cube % "0.5", "c.wrl")
    smooth = loads(cube % "3.2", "c.wrl")
    assert sharp.n_vertices == 24 and smooth.n_vertices == 8
    assert np.allclose(np.abs(sharp.normals).max(axis=1), 1.0)
    assert np.allclose(np.abs(smooth.normals), 1 / np.sqrt(3))


def test_transforms_cameras_lights_groups():
    s = loads(HEADER + """
        DEF cam PerspectiveCamera { position 0 0 10 heightAngle 0.5 }
        DirectionalLight { direction 0 -1 0 intensity 0.5 }
        Switch { whichChild -1 DEF tri Separator {
            Coordinate3 { point [0 0 0, 1 0 0, 0 1 0] } IndexedFaceSet { coordIndex [0 1 2] } } }
        Separator { Translation { translation 5 0 0 } USE tri
                    PointLight { location 1 2 3 } }
        Transform { translation 0 5 0 scaleFactor 2 2 2 }
        USE tri""", "x.wrl")
    assert s.n_triangles == 2
    assert np.allclose(sorted(s.positions[:, 0].max() for _ in [0]), [6.0]) or \
        np.isclose(s.positions[:, 0].max(), 6.0)
    assert np.isclose(s.positions[:, 1].max(), 7.0)      # translated 5, scaled 2
    assert isinstance(s.cameras[0], clraster.PerspectiveCamera)
    assert s.cameras[0].height_angle == 0.5
    assert [type(li).__name__ for li in s.lights] == ["DirectionalLight", "PointLight"]
    assert np.allclose(s.lights[1].location, (6, 2, 3))


def test_gzip_and_crlf(tmp_path):
    text = (HEADER + "Coordinate3 { point [0 0 0, 1 0 0, 0 1 0] }\r\n"
            "IndexedFaceSet { coordIndex [0, 1, 2, -1] }\r\n")
    p = tmp_path / "g.wrl.gz"
    p.write_bytes(gzip.compress(text.encode()))
    assert clraster.load(p).n_triangles == 1


def test_out_of_range_index_warns_and_skips_face():
    s = loads(HEADER + "Coordinate3 { point [0 0 0, 1 0 0, 0 1 0] }\n"
              "IndexedFaceSet { coordIndex [0 1 2 -1 0 1 7 -1] }", "x.wrl")
    assert s.n_triangles == 1
    assert any("out of range" in w and "7" in w for w in s.warnings)
