"""Generated scenes for tests and benchmarks (nothing to download)."""
import numpy as np

from .model import Material, Scene


def uv_sphere(n_lat, n_lon, radius=1.0, center=(0.0, 0.0, 0.0), material=0):
    """(positions, normals, triangles) of a closed UV sphere: 2 * n_lon * (n_lat - 1) CCW
    triangles seen from outside, smooth normals."""
    theta = np.linspace(0, np.pi, n_lat + 1)[1:-1]
    phi = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(th) * np.cos(ph), np.cos(th), -np.sin(th) * np.sin(ph)], -1)
    n = np.concatenate([[[0, 1, 0]], ring.reshape(-1, 3), [[0, -1, 0]]])
    top, bottom = 0, len(n) - 1
    idx = 1 + np.arange((n_lat - 1) * n_lon).reshape(n_lat - 1, n_lon)
    nxt = np.roll(idx, -1, axis=1)
    tris = [np.column_stack([np.full(n_lon, top), idx[0], nxt[0]])]
    a, b, c, d = idx[:-1], nxt[:-1], idx[1:], nxt[1:]
    tris.append(np.stack([a, c, b], -1).reshape(-1, 3))
    tris.append(np.stack([b, c, d], -1).reshape(-1, 3))
    tris.append(np.column_stack([idx[-1], np.full(n_lon, bottom), nxt[-1]]))
    tris = np.concatenate(tris)
    return n * radius + np.asarray(center, float), n.copy(), tris.astype(np.int32)


def sphere_rings(n_triangles):
    """(n_lat, n_lon) of a :func:`uv_sphere` with about ``n_triangles`` triangles."""
    n_lon = max(3, int(np.sqrt(n_triangles / 2.0) * 1.4))
    return max(2, int(round(n_triangles / (2.0 * n_lon))) + 1), n_lon


def sphere_scene(n_triangles=2000, radius=1.0, center=(0.0, 0.0, 0.0), material=None, **kw):
    """A scene holding one sphere with about ``n_triangles`` triangles."""
    pos, nrm, tri = uv_sphere(*sphere_rings(n_triangles), radius, center)
    mat = material or Material(diffuse=(0.8, 0.3, 0.2), specular=(0.6, 0.6, 0.6),
                               shininess=0.3)
    return Scene(pos, nrm, tri, materials=[mat], triangle_cull=np.ones(len(tri), bool), **kw)


def grid_mesh(nx, ny, size=2.0, jitter=0.0, z=0.0, seed=0):
    """A flat nx x ny grid of quads (two triangles each) in the z plane, facing +Z; interior
    vertices jittered by up to ``jitter`` of a cell."""
    xs = np.linspace(-size / 2, size / 2, nx + 1)
    ys = np.linspace(-size / 2, size / 2, ny + 1)
    gx, gy = np.meshgrid(xs, ys)
    pos = np.column_stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)])
    if jitter:
        rng = np.random.default_rng(seed)
        cell = size / max(nx, ny)
        inner = ((gx > -size / 2) & (gx < size / 2) & (gy > -size / 2) & (gy < size / 2)).ravel()
        pos[inner, :2] += rng.uniform(-jitter, jitter, (inner.sum(), 2)) * cell
    i = np.arange((ny + 1) * (nx + 1)).reshape(ny + 1, nx + 1)
    a, b, c, d = i[:-1, :-1], i[:-1, 1:], i[1:, :-1], i[1:, 1:]
    tris = np.concatenate([np.stack([a, b, d], -1).reshape(-1, 3),
                           np.stack([a, d, c], -1).reshape(-1, 3)])
    return pos, np.tile([0.0, 0.0, 1.0], (len(pos), 1)), tris.astype(np.int32)


def fan_mesh(n, radius=1.0, z=0.0):
    """A disc of ``n`` triangles around a centre vertex, facing +Z."""
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    rim = np.column_stack([np.cos(ang), np.sin(ang), np.zeros(n)]) * radius
    pos = np.concatenate([[[0.0, 0.0, 0.0]], rim]) + (0, 0, z)
    tris = np.column_stack([np.zeros(n), 1 + np.arange(n), 1 + (np.arange(n) + 1) % n])
    return pos, np.tile([0.0, 0.0, 1.0], (len(pos), 1)), tris.astype(np.int32)


def quad_layers(n_layers, size=2.2, z_near=-1.0, z_far=-3.0):
    """``n_layers`` screen-filling quads from far to near (submitted back to front)."""
    pos, nrm, tris = [], [], []
    for k, z in enumerate(np.linspace(z_far, z_near, n_layers)):
        base = 4 * k
        pos += [(-size * -z, -size * -z, z), (size * -z, -size * -z, z),
                (size * -z, size * -z, z), (-size * -z, size * -z, z)]
        nrm += [(0, 0, 1.0)] * 4
        tris += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(pos, float), np.array(nrm, float), np.array(tris, np.int32)


def merge(*meshes):
    """Concatenate (positions, normals, triangles) meshes; returns the arrays and, per
    triangle, the index of the mesh it came from."""
    pos, nrm, tri, which, base = [], [], [], [], 0
    for k, (p, n, t) in enumerate(meshes):
        pos.append(p)
        nrm.append(n)
        tri.append(t + base)
        which.append(np.full(len(t), k))
        base += len(p)
    return np.concatenate(pos), np.concatenate(nrm), np.concatenate(tri), np.concatenate(which)


def torus_quads(n_quads, major=1.0, minor=0.35):
    """A torus of about ``n_quads`` quads: (positions (P, 3), quads (Q, 4) vertex indices,
    counter-clockwise seen from outside)."""
    n_u = int(np.sqrt(n_quads * 2))
    n_v = max(3, int(n_quads / n_u))
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n_u, endpoint=False),
                       np.linspace(0, 2 * np.pi, n_v, endpoint=False), indexing="ij")
    r = major + minor * np.cos(v)
    pos = np.column_stack([(r * np.cos(u)).ravel(), (minor * np.sin(v)).ravel(),
                           (r * np.sin(u)).ravel()])
    i, j = np.meshgrid(np.arange(n_u), np.arange(n_v), indexing="ij")
    a = i * n_v + j
    b = ((i + 1) % n_u) * n_v + j
    c = ((i + 1) % n_u) * n_v + (j + 1) % n_v
    d = i * n_v + (j + 1) % n_v
    return pos, np.column_stack([a.ravel(), d.ravel(), c.ravel(), b.ravel()])
