"""The API side of the promise: odd arguments to Renderer.render and odd names and
textures through clraster.load end in project errors or warnings, as safe single lines."""
import shutil

import numpy as np
import pytest

import clraster
from clraster.scene.vrml import loads
from conftest import SCENES


@pytest.mark.parametrize("camera", [
    clraster.OrthographicCamera(position=(0, 0, 5), height=0),
    clraster.OrthographicCamera(height=float("nan")),
    clraster.PerspectiveCamera(height_angle=0.0),
    clraster.PerspectiveCamera(height_angle=np.pi),
    clraster.PerspectiveCamera(position=(0, 0)),
    clraster.PerspectiveCamera(position=(0, 0, float("inf"))),
    "x", 5])
def test_render_refuses_cameras_it_cannot_view_from(renderer, camera):
    scene = clraster.load(SCENES / "course_sample.wrl")
    with pytest.raises(clraster.RenderOptionError, match="camera"):
        renderer.render(scene, 32, 24, camera=camera)


@pytest.mark.parametrize("scene", ["scene.wrl", None, 3])
def test_render_refuses_what_is_not_a_scene(renderer, scene):
    with pytest.raises(clraster.RenderOptionError, match="clraster.load"):
        renderer.render(scene, 32, 24)


def test_names_with_control_characters_give_safe_messages():
    name = "/tmp/\x1b[31mred\x07" + "z" * 5000 + ".wrl"
    with pytest.raises(clraster.ParseError) as info:
        loads("#VRML V1.0 ascii\nCube { width x }", name)
    text = str(info.value)
    assert "\x1b" not in text and "\x07" not in text and len(text) <= 400
    s = loads("#VRML V1.0 ascii\nFoo { } Cube { }", name)
    assert s.warnings and all("\x1b" not in w and len(w) <= 400 for w in s.warnings)


def test_textures_are_held_to_a_total_pixel_budget(tmp_path):
    Image = pytest.importorskip("PIL.Image")
    Image.fromarray(np.zeros((100, 100, 3), np.uint8)).save(tmp_path / "t.png")
    for i in range(5):
        shutil.copy(tmp_path / "t.png", tmp_path / f"t{i}.png")
    text = "#VRML V1.0 ascii\n" + "".join(
        f'Separator {{ Texture2 {{ filename "t{i}.png" }} Cube {{ }} }}\n' for i in range(5))
    (tmp_path / "w.wrl").write_text(text)
    s = clraster.load(tmp_path / "w.wrl",
                      limits=clraster.LoadLimits(max_total_texture_pixels=25_000))
    assert len(s.textures) == 2 and s.n_triangles == 60          # the rest drawn untextured
    assert sum("max_total_texture_pixels" in w for w in s.warnings) == 3
