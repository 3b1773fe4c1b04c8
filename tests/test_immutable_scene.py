"""A Scene's arrays are read-only, and cameras are values: look_at and fit return new ones."""
import copy
import pickle

import numpy as np
import pytest

import clraster
from clraster.scene import meshes
from clraster.scene.model import ARRAY_FIELDS

from conftest import SCENES


def _arrays(scene):
    return {n: getattr(scene, n) for n in ARRAY_FIELDS if getattr(scene, n) is not None}


@pytest.mark.parametrize("make", [lambda: meshes.sphere_scene(100),
                                  lambda: clraster.load(SCENES / "course_sample.wrl"),
                                  lambda: clraster.load(SCENES / "primitives_and_lights.wrl")])
def test_scene_arrays_are_read_only(make):
    scene = make()
    arrays = _arrays(scene)
    assert {"positions", "normals", "triangles", "vertex_material"} <= set(arrays)
    for name, arr in arrays.items():
        assert not arr.flags.writeable, name
        with pytest.raises(ValueError):
            arr[...] = arr
    for other in (copy.deepcopy(scene), pickle.loads(pickle.dumps(scene)),
                  scene.translated((1, 2, 3))):
        for name, arr in _arrays(other).items():
            assert not arr.flags.writeable, name
    scene.triangle_cull = np.ones(scene.n_triangles, bool)      # a new array: read-only too
    assert not scene.triangle_cull.flags.writeable


def test_scene_does_not_freeze_the_callers_arrays():
    p, n, t = meshes.grid_mesh(2, 2)
    p = np.ascontiguousarray(p, np.float64)
    clraster.Scene(p, n, t)
    assert p.flags.writeable


def test_look_at_and_fit_return_new_cameras():
    scene = meshes.sphere_scene(100)
    for cam in (clraster.PerspectiveCamera(position=(0, 0, 5)),
                clraster.OrthographicCamera(position=(0, 0, 5))):
        before = copy.deepcopy(cam)
        aimed = cam.look_at((1, 0, 0))
        fitted = aimed.fit(scene, 4 / 3)
        assert cam == before and aimed is not cam and fitted is not aimed
        assert aimed.orientation != before.orientation
        assert fitted != aimed
        assert type(fitted) is type(cam)
