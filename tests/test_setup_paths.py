"""Setup's two paths give the same records: the branch-free fast path (triangles that need no
clipping) against the general path (clipping, lines, points) run on every primitive, byte by
byte, on triangles near every clip plane, degenerate ones, ones that snap to zero area,
back faces, lines and points, in the kernel variants that change setup's code."""
import numpy as np
import pytest

import clraster
from clraster import layout
from clraster.scene.model import Material

W, H = 64, 48
NEAR = 0.1
CLIP_PLANES = ("near", "x+", "x-", "y+", "y-")


def plane_distances(clip, guard_x, guard_y):
    """(N, 5) distances of clip-space points to setup's clip planes (>= 0 inside)."""
    x, y, z, w = (clip[:, k].astype(np.float32) for k in range(4))
    gx, gy = np.float32(guard_x), np.float32(guard_y)
    return np.stack([w - z, gx * w - x, gx * w + x, gy * w - y, gy * w + y], axis=1)


def hostile_scene(seed=7, n_random=1501):
    """Triangles around a camera at the origin (looking down -z): random ones of every size
    from far below a subpixel to far past the guard band, some crossing the near plane,
    some straddling each guard-band plane, some with a vertex exactly on the near plane;
    repeated and collinear vertices; either winding; two materials per vertex (flat
    shading's mean), one transparent; lines and points, also crossing the near plane."""
    rng = np.random.default_rng(seed)
    pos = []
    tris = []

    def tri(a, b, c):
        base = len(pos)
        pos.extend([a, b, c])
        tris.append([base, base + 1, base + 2])

    for _ in range(n_random):         # random size and place, either winding
        centre = np.array([rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), -rng.uniform(0.05, 6)])
        scale = 10.0 ** rng.uniform(-6, 4)
        tri(*(centre + scale * rng.normal(size=(3, 3))))
    for z in (-NEAR, -NEAR * (1 + 1e-7), -NEAR * (1 - 1e-7)):   # at the near plane
        for _ in range(40):
            a = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), z])
            tri(a, a + rng.normal(size=3) * 0.3, a + rng.normal(size=3) * 0.3)
    for axis in (0, 1):               # straddling a guard-band plane (|ndc| ~ 256 or more)
        for sign in (1.0, -1.0):
            for _ in range(40):
                a = np.array([0.0, 0.0, -rng.uniform(0.5, 3)])
                a[axis] = sign * -a[2] * 10.0 ** rng.uniform(1.5, 3.5)
                tri(a, a + rng.normal(size=3) * np.abs(a[axis]) * 0.2,
                    a + rng.normal(size=3) * np.abs(a[axis]) * 0.2)
    for _ in range(60):               # degenerate: repeated or collinear vertices
        a = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), -rng.uniform(1, 4)])
        d = rng.normal(size=3)
        tri(a, a, a + d) if rng.random() < 0.5 else tri(a, a + d, a + 2.5 * d)
    for _ in range(60):               # a few subpixels across: many snap to zero area
        a = np.array([rng.uniform(-1, 1), rng.uniform(-1, 1), -2.0])
        tri(a, a + rng.normal(size=3) * 3e-4, a + rng.normal(size=3) * 3e-4)
    n_tri_vertices = len(pos)
    for _ in range(80):               # line and point vertices, some behind the eye
        pos.append([rng.uniform(-2, 2), rng.uniform(-1.5, 1.5), rng.uniform(-5, 0.5)])
    p = np.array(pos, float)
    t = np.array(tris, np.int32)
    lines = n_tri_vertices + rng.integers(0, 80, (60, 2)).astype(np.int32)
    points = n_tri_vertices + rng.integers(0, 80, 40).astype(np.int32)
    mats = [Material(diffuse=(0.8, 0.3, 0.2)), Material(diffuse=(0.2, 0.5, 0.9)),
            Material(diffuse=(0.3, 0.9, 0.3), transparency=0.5)]
    s = clraster.Scene(p, rng.normal(size=p.shape), t,
                       triangle_material=rng.integers(0, 3, len(t)).astype(np.int32),
                       vertex_material=rng.integers(0, 2, len(p)).astype(np.int32),
                       triangle_cull=rng.random(len(t)) < 0.5, materials=mats,
                       lines=lines, line_lit=rng.random(len(lines)) < 0.5, points=points)
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 0.0))]
    s.lights = [clraster.DirectionalLight(direction=(-0.4, -0.5, -1.0)),
                clraster.PointLight(location=(1.0, 1.0, 1.0))]
    return s


def setup_both_ways(renderer, scene, **options):
    """(stage buffers, records as run, records of the general path alone)"""
    st = renderer.run_stages(scene, W, H, **options)
    as_run = renderer.read(st.tris, layout.TRI_SETUP, st.n_setup)
    buf, n = renderer.setup.run(renderer.queue, st.plan.variant, st.scene_buffers, st.verts,
                                st.uniforms, st.lights, general_only=True)
    general = renderer.read(buf, layout.TRI_SETUP, n)
    return st, as_run, general


def assert_same_records(as_run, general):
    assert len(as_run) == len(general)
    size = layout.TRI_SETUP.itemsize
    mismatch = np.flatnonzero((as_run.view(np.uint8).reshape(len(as_run), size)
                               != general.view(np.uint8).reshape(len(general), size)).any(1))
    assert mismatch.size == 0, (f"{mismatch.size} records differ, first {mismatch[:5]}: "
                                f"{as_run[mismatch[:1]]} vs {general[mismatch[:1]]}")


VARIANTS = [dict(), dict(cull="none"), dict(cull="back"), dict(shading="flat"),
            dict(shading="flat", projection="parallel", cull="none"),
            dict(depth_format="zw", interpolation="affine"), dict(depth_format="view_z"),
            dict(samples=4, subpixel_bits=4), dict(fast_math=True)]


@pytest.mark.parametrize("options", VARIANTS, ids=lambda o: "-".join(f"{k}={v}" for k, v in
                                                                      o.items()) or "default")
def test_fast_path_matches_general_path(renderer, options):
    scene = hostile_scene()
    st, as_run, general = setup_both_ways(renderer, scene, near=NEAR, far=50.0, **options)
    assert_same_records(as_run, general)

    # both paths are exercised: records of triangles wholly inside every clip plane (the
    # fast path's) and of triangles the general path clips, lines and points
    clip = renderer.read(st.verts, layout.VERTEX_OUT, scene.n_vertices)["clip_pos"]
    vp = st.params.uniforms[0]["viewport"]
    d = plane_distances(clip, vp[2], vp[3])[scene.triangles]          # (T, 3, 5)
    inside = ~(d < 0).any(axis=(1, 2))
    src = as_run["src_tri"]
    drawn_tri = src[src < scene.n_triangles]
    assert inside[drawn_tri].sum() > 100, "few triangles took the fast path"
    assert (~inside[drawn_tri]).sum() > 20, "few clipped triangles were drawn"
    for k, plane in enumerate(CLIP_PLANES):
        crosses = (d[:, :, k] < 0).any(axis=1) & (d[:, :, k] >= 0).any(axis=1)
        assert crosses[drawn_tri].any(), f"no drawn triangle crosses the {plane} plane"
    assert (src >= scene.n_triangles).any(), "no line or point was drawn"
    if options.get("cull") != "back":
        assert (as_run["flags"] & layout.SETUP_FLAG_BACKFACING).any(), "no back face drawn"


def test_padding_and_single_primitive(renderer):
    """Counts that are not a multiple of the fast path's batch, down to one triangle."""
    drawn = 0
    for n in (1, 2, 33, 2049):
        scene = hostile_scene(seed=n, n_random=n)
        sub = clraster.Scene(scene.positions, scene.normals, scene.triangles[:n],
                             materials=scene.materials)
        sub.cameras = scene.cameras
        _, as_run, general = setup_both_ways(renderer, sub, near=NEAR, far=50.0, cull="none")
        assert_same_records(as_run, general)
        drawn += len(as_run)
    assert drawn > 100


def test_repeated_frames_leave_no_stale_records(renderer):
    """A frame after a bigger one (pooled buffers hold its records and sources) gives the
    same records as in a fresh renderer."""
    big, small = hostile_scene(seed=1, n_random=3000), hostile_scene(seed=2, n_random=300)
    renderer.render(big, W, H, near=NEAR, far=50.0)
    _, after_big, general = setup_both_ways(renderer, small, near=NEAR, far=50.0)
    assert_same_records(after_big, general)
    fresh = clraster.Renderer(renderer.device.name)
    st = fresh.run_stages(small, W, H, near=NEAR, far=50.0)
    assert_same_records(after_big, fresh.read(st.tris, layout.TRI_SETUP, st.n_setup))
