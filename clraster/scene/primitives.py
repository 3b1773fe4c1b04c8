"""VRML 1.0 primitive shapes tessellated into triangle meshes, in object space.

Each returns (positions (N,3), normals (N,3), uv (N,2), triangles (T,3), part (T,)), CCW seen
from outside; ``part`` numbers follow the spec's order for per-part materials:
Cube faces front(+Z), back, left(-X), right, top(+Y), bottom; Cylinder sides, top, bottom;
Cone sides, bottom.  Texture coordinates as the spec gives them."""
import numpy as np

SEGMENTS = 48          # around the axis; looks round at 1080p for a shape filling the view
RINGS = 24             # sphere latitude bands


def max_triangles(kind):
    """Triangles a Cube, Sphere, Cone or Cylinder can have, whatever its fields."""
    return {"Cube": 12, "Sphere": 2 * RINGS * SEGMENTS}.get(kind, 4 * SEGMENTS)


def _quad_faces(pos, nrm, uv, quads, part):
    tris = []
    for q in quads:
        tris += [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
    return pos, nrm, uv, np.array(tris), np.repeat(part, 2)


def cube(width=2.0, height=2.0, depth=2.0):
    x, y, z = width / 2, height / 2, depth / 2
    # per face: corners CCW from outside starting bottom-left of the texture, normal
    faces = [
        ([(-x, -y, z), (x, -y, z), (x, y, z), (-x, y, z)], (0, 0, 1)),      # front
        ([(x, -y, -z), (-x, -y, -z), (-x, y, -z), (x, y, -z)], (0, 0, -1)),  # back
        ([(-x, -y, -z), (-x, -y, z), (-x, y, z), (-x, y, -z)], (-1, 0, 0)),  # left
        ([(x, -y, z), (x, -y, -z), (x, y, -z), (x, y, z)], (1, 0, 0)),      # right
        ([(-x, y, z), (x, y, z), (x, y, -z), (-x, y, -z)], (0, 1, 0)),      # top
        ([(-x, -y, -z), (x, -y, -z), (x, -y, z), (-x, -y, z)], (0, -1, 0)),  # bottom
    ]
    pos, nrm, uv, quads = [], [], [], []
    for k, (corners, n) in enumerate(faces):
        quads.append([4 * k + i for i in range(4)])
        pos += corners
        nrm += [n] * 4
        uv += [(0, 0), (1, 0), (1, 1), (0, 1)]
    return _quad_faces(np.array(pos, float), np.array(nrm, float), np.array(uv, float),
                       quads, np.arange(6))


def sphere(radius=1.0, rings=RINGS, segments=SEGMENTS):
    th = np.linspace(0, np.pi, rings + 1)                 # from the top (+Y)
    ph = np.linspace(0, 2 * np.pi, segments + 1)          # s = 0 at the back (-Z)
    T, P = np.meshgrid(th, ph, indexing="ij")
    n = np.stack([-np.sin(T) * np.sin(P), np.cos(T), -np.sin(T) * np.cos(P)], -1)
    uv = np.stack([P / (2 * np.pi), 1 - T / np.pi], -1)
    idx = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]
    tris = np.concatenate([np.stack([a, c, d], -1)[:-1].reshape(-1, 3),
                           np.stack([a, d, b], -1)[1:].reshape(-1, 3)])
    n = n.reshape(-1, 3)
    return n * radius, n.copy(), uv.reshape(-1, 2), tris, np.zeros(len(tris), np.int64)


def _disc(y, radius, up, segments, part):
    ang = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    rim = np.column_stack([-np.sin(ang) * radius, np.full(segments, y), -np.cos(ang) * radius])
    pos = np.vstack([[0, y, 0], rim])
    uv = np.vstack([[0.5, 0.5], np.column_stack([0.5 - 0.5 * np.sin(ang),
                                                  0.5 + (0.5 if up else -0.5) * np.cos(ang)])])
    nrm = np.tile([0, 1.0 if up else -1.0, 0], (segments + 1, 1))
    k = np.arange(segments)
    nxt = (k + 1) % segments
    tris = np.column_stack([np.zeros(segments, int), 1 + k, 1 + nxt])
    if not up:
        tris = tris[:, [0, 2, 1]]
    return pos, nrm, uv, tris, np.full(segments, part)


#: a side slope past which its square would overflow a double: normals taken from 1 / slope
STEEP_SLOPE = 1e150


def _side_normals(dirs, r_bottom, r_top, height):
    """Unit normals of a cone or cylinder side along the outward unit ``dirs``: dirs plus
    the slope (r_bottom - r_top) / height upwards; for a slope whose square would
    overflow (a height below the radius by more than 150 orders of magnitude), the same
    direction as dirs scaled by 1 / slope plus one upwards."""
    slope = (r_bottom - r_top) / height
    if abs(slope) < STEEP_SLOPE:
        n = dirs + np.array([0, slope, 0])
    else:
        n = dirs * (height / (r_bottom - r_top)) + np.array([0, np.sign(slope), 0])
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def _side(r_bottom, r_top, height, segments, part):
    ang = np.linspace(0, 2 * np.pi, segments + 1)
    s = ang / (2 * np.pi)
    dirs = np.column_stack([-np.sin(ang), np.zeros_like(ang), -np.cos(ang)])
    n = _side_normals(dirs, r_bottom, r_top, height)
    bottom = dirs * r_bottom + (0, -height / 2, 0)
    top = dirs * r_top + (0, height / 2, 0)
    if r_top == 0:              # cone apex: one vertex per segment, normal at mid-angle
        mid = (ang[:-1] + ang[1:]) / 2
        md = _side_normals(np.column_stack([-np.sin(mid), np.zeros_like(mid), -np.cos(mid)]),
                           r_bottom, r_top, height)
        top = np.tile([0, height / 2, 0], (segments, 1))
        pos = np.vstack([bottom, top])
        nrm = np.vstack([n, md])
        uv = np.vstack([np.column_stack([s, np.zeros_like(s)]),
                        np.column_stack([(s[:-1] + s[1:]) / 2, np.ones(segments)])])
        k = np.arange(segments)
        tris = np.column_stack([k, k + 1, segments + 1 + k])
        return pos, nrm, uv, tris, np.full(segments, part)
    pos = np.vstack([bottom, top])
    nrm = np.vstack([n, n])
    uv = np.vstack([np.column_stack([s, np.zeros_like(s)]), np.column_stack([s, np.ones_like(s)])])
    k = np.arange(segments)
    m = segments + 1
    tris = np.concatenate([np.column_stack([k, k + 1, m + k + 1]),
                           np.column_stack([k, m + k + 1, m + k])])
    return pos, nrm, uv, tris, np.full(2 * segments, part)


def _merge(pieces):
    pos, nrm, uv, tris, part, base = [], [], [], [], [], 0
    for p, n, u, t, pa in pieces:
        pos.append(p)
        nrm.append(n)
        uv.append(u)
        tris.append(t + base)
        part.append(pa)
        base += len(p)
    if not pieces:
        z = np.zeros((0, 3))
        return z, z, np.zeros((0, 2)), np.zeros((0, 3), np.int64), np.zeros(0, np.int64)
    return (np.vstack(pos), np.vstack(nrm), np.vstack(uv), np.vstack(tris).astype(np.int64),
            np.concatenate(part))


def cylinder(radius=1.0, height=2.0, parts=("SIDES", "TOP", "BOTTOM"), segments=SEGMENTS):
    parts = set(parts) if "ALL" not in parts else {"SIDES", "TOP", "BOTTOM"}
    pieces = []
    if "SIDES" in parts:
        pieces.append(_side(radius, radius, height, segments, 0))
    if "TOP" in parts:
        pieces.append(_disc(height / 2, radius, True, segments, 1))
    if "BOTTOM" in parts:
        pieces.append(_disc(-height / 2, radius, False, segments, 2))
    return _merge(pieces)


def cone(bottom_radius=1.0, height=2.0, parts=("SIDES", "BOTTOM"), segments=SEGMENTS):
    parts = set(parts) if "ALL" not in parts else {"SIDES", "BOTTOM"}
    pieces = []
    if "SIDES" in parts:
        pieces.append(_side(bottom_radius, 0.0, height, segments, 0))
    if "BOTTOM" in parts:
        pieces.append(_disc(-height / 2, bottom_radius, False, segments, 1))
    return _merge(pieces)
