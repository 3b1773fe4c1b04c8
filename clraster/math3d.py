"""4x4 homogeneous matrices in float64 (course text eq. 1-8), column-vector convention."""
import numpy as np

#: largest world coordinate a scene may hold.  The device works in float32 (largest finite
#: 3.4e38): a vertex past this bound turns into infinity there once it is moved relative to
#: the scene's origin or multiplied by the view matrix, and one infinite vertex blacks out
#: the image.  Loaders treat such coordinates as they treat NaN.
MAX_COORDINATE = 1e38


def translate(t):
    """Eq. 4: translation by (tx, ty, tz)."""
    m = np.eye(4)
    m[:3, 3] = t
    return m


def rotate_x(theta):
    """Eq. 5: rotation by theta (radians) about X, right-handed."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rotate_y(theta):
    """Eq. 6: rotation about Y."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def rotate_z(theta):
    """Eq. 7: rotation about Z."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def scale(s):
    """Eq. 8: scaling by (sx, sy, sz)."""
    return np.diag([s[0], s[1], s[2], 1.0])


def rotate_axis_angle(axis, angle):
    """Rotation by ``angle`` radians about ``axis`` (VRML SFRotation); zero axis: identity."""
    m = np.eye(4)
    if angle == 0.0:                          # (the default scaleOrientation: no norm)
        return m
    axis = np.asarray(axis, dtype=np.float64)
    norm = np.linalg.norm(axis)
    if norm == 0.0:
        return m
    x, y, z = axis / norm
    c, s = np.cos(angle), np.sin(angle)
    t = 1 - c
    m[:3, :3] = [[t * x * x + c, t * x * y - s * z, t * x * z + s * y],
                 [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
                 [t * x * z - s * y, t * y * z + s * x, t * z * z + c]]
    return m


def perspective(height_angle, aspect, near):
    """Perspective projection (eq. 2-3 generalised to a view volume), reversed depth.

    Camera space looks down -Z.  clip = (x f / aspect, y f, near, -z): after the divide by
    w = -z (> 0 in front of the camera) the depth key z/w = near / distance is 1 at the near
    plane and falls towards 0 far away; it is affine in screen space, so it interpolates
    exactly and keeps float32 precision at every distance (reversed-Z)."""
    f = 1.0 / np.tan(height_angle / 2.0)
    return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0], [0, 0, 0, near], [0, 0, -1, 0]],
                    dtype=np.float64)


def parallel(height, aspect, near, far):
    """Parallel projection (eq. 1 generalised): full view height ``height``; depth key
    (z + far) / (far - near) is 1 at the near plane and 0 at the far plane."""
    return np.array([[2.0 / (height * aspect), 0, 0, 0], [0, 2.0 / height, 0, 0],
                     [0, 0, 1.0 / (far - near), far / (far - near)], [0, 0, 0, 1]],
                    dtype=np.float64)


def transform_points(m, pts):
    pts = np.asarray(pts, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):   # NaN input stays NaN; callers check
        return pts @ m[:3, :3].T + m[:3, 3]


def transform_point_sets(points, matrices):
    """transform_points of each (n, 3) array of ``points`` by its matrix (None: left as it
    is), the arrays of as many points stacked into one product: numpy's stacked matmul runs
    each item as the 2-D product does (the transposed 3x3 a view either way), so every array
    gets the bits of its own call."""
    out = list(points)
    by_count = {}
    for k, (p, m) in enumerate(zip(points, matrices)):
        if m is not None:
            by_count.setdefault(len(p), []).append(k)
    for ks in by_count.values():
        if len(ks) == 1:
            out[ks[0]] = transform_points(matrices[ks[0]], points[ks[0]])
            continue
        m = np.stack([matrices[k] for k in ks])
        with np.errstate(invalid="ignore", over="ignore"):
            moved = np.matmul(np.stack([np.asarray(points[k], dtype=np.float64) for k in ks]),
                              np.transpose(m[:, :3, :3], (0, 2, 1))) + m[:, None, :3, 3]
        for k, w in zip(ks, moved):
            out[k] = w
    return out


def cofactor(a):
    """The cofactor matrix of a 3x3 ``a`` (det(a) inv(a).T where a is invertible): it maps
    normals like the inverse transpose, up to the factor det(a), and needs no inverse, so a
    singular ``a`` (a scale by 0) still gives an answer: the normals of a shape flattened
    onto a plane turn to the plane's normal, those of one squashed further turn to zero."""
    c0, c1, c2 = a[:, 0], a[:, 1], a[:, 2]
    return np.column_stack([np.cross(c1, c2), np.cross(c2, c0), np.cross(c0, c1)])


def normal_matrix(m):
    """The 3x3 that maps normals under m: the inverse transpose of m's 3x3 (non-uniform
    scales), or where that does not exist or overflows, the cofactor matrix."""
    a = m[:3, :3]
    with np.errstate(all="ignore"):
        det = np.linalg.det(a)
        if det != 0 and np.isfinite(det):
            inv_t = np.linalg.inv(a).T
            if np.isfinite(inv_t).all():
                return inv_t
        return cofactor(a)


def transform_normals(m, normals):
    """Normals under :func:`normal_matrix` of m."""
    with np.errstate(all="ignore"):
        return np.asarray(normals, dtype=np.float64) @ normal_matrix(m).T
