"""Frame read-back: colour at render, depth and triangle ids from the device when first
used, from buffers that later renders do not write."""
import numpy as np
import pyopencl
import pytest

import clraster
from clraster.scene import meshes


def _sphere(center):
    s = meshes.sphere_scene(800, center=center)
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 4.0))]
    return s


def _eager(renderer, scene, w, h, **kw):
    """(colour, depth, ids) of one frame, every buffer read right after its stages ran."""
    st = renderer.run_stages(scene, w, h, **kw)
    n = st.plan.out_width * st.plan.out_height
    shape = (st.plan.out_height, st.plan.out_width)
    rgba = renderer.read(st.color, np.uint8, 4 * n).reshape(shape + (4,))
    return (rgba[:, :, :3], renderer.read(st.depth, np.float32, n).reshape(shape),
            renderer.read(st.tri_id, np.int32, n).reshape(shape))


@pytest.mark.parametrize("samples", [1, 4])
def test_first_frames_depth_and_ids_survive_the_next_render(renderer, samples):
    a, b = _sphere((-0.6, 0.0, 0.0)), _sphere((0.7, 0.3, -0.5))
    want = _eager(renderer, a, 96, 64, samples=samples)
    first = renderer.render(a, 96, 64, samples=samples)
    second = renderer.render(b, 96, 64, samples=samples)
    renderer.render(b, 48, 32, samples=samples)          # and one more, another size
    assert np.array_equal(first.depth, want[1])
    assert np.array_equal(first.triangle_id, want[2])
    assert np.array_equal(first.color, want[0])
    other = _eager(renderer, b, 96, 64, samples=samples)
    assert np.array_equal(second.triangle_id, other[2])
    assert not np.array_equal(first.triangle_id, second.triangle_id)


def test_depth_and_ids_are_read_when_first_used_and_once(renderer, monkeypatch):
    s = _sphere((0.0, 0.0, 0.0))
    w, h = 80, 60
    renderer.render(s, w, h)                        # builds and uploads out of the count
    reads = []
    real = pyopencl.enqueue_copy

    def counting(queue, dest, src, **kw):
        if isinstance(dest, np.ndarray) and dest.size >= w * h:
            reads.append(dest.dtype)
        return real(queue, dest, src, **kw)
    monkeypatch.setattr(pyopencl, "enqueue_copy", counting)
    frame = renderer.render(s, w, h)
    frame.color
    assert reads == [np.uint8]
    frame.depth
    frame.depth
    assert reads == [np.uint8, np.float32]
    frame.triangle_id
    assert reads == [np.uint8, np.float32, np.int32]
    assert frame.depth.shape == (h, w) and frame.triangle_id.shape == (h, w)


def test_unread_frames_give_their_buffers_back(renderer, monkeypatch):
    """A loop of renders whose depth is never read settles on two buffers, not one a frame."""
    s = _sphere((0.0, 0.0, 0.0))
    pool = renderer.shade.pool
    made = set()
    real_get = pool.get

    def spying(name, nbytes):
        buf = real_get(name, nbytes)
        if name == "depth":
            made.add(buf.int_ptr)
        return buf
    monkeypatch.setattr(pool, "get", spying)
    frame = None
    for _ in range(6):
        frame = renderer.render(s, 64, 48)
    assert len(made) <= 2
    assert frame.depth.shape == (48, 64)


def test_frames_made_from_arrays_keep_them():
    c = np.zeros((2, 3, 3), np.uint8)
    d = np.full((2, 3), np.inf, np.float32)
    i = np.full((2, 3), -1, np.int32)
    f = clraster.Frame(c, d, i, {"n_triangles": 0})
    assert f.color is c and f.depth is d and f.triangle_id is i
    assert "n_triangles" in repr(f)


@pytest.mark.parametrize("size", [(16, 8), (17, 5), (13, 3), (9, 7), (1, 1)])
def test_colour_is_the_rgb_of_the_shaded_image_at_every_size(renderer, size):
    """The read-back packs RGBA to RGB on the device, 4 pixels a work-item and the 1-3 left
    over one by one: every pixel count modulo 4."""
    w, h = size
    s = _sphere((0.1, -0.1, 0.0))
    frame = renderer.render(s, w, h)
    want = _eager(renderer, s, w, h)[0]
    assert frame.color.shape == (h, w, 3) and frame.color.flags.c_contiguous
    assert np.array_equal(frame.color, want)
    assert frame.color.any()
