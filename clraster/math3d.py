"""4x4 homogeneous matrices in float64 (course text eq. 1-8), column-vector convention."""
import numpy as np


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
    axis = np.asarray(axis, dtype=np.float64)
    norm = np.linalg.norm(axis)
    m = np.eye(4)
    if norm == 0.0 or angle == 0.0:
        return m
    x, y, z = axis / norm
    c, s, t = np.cos(angle), np.sin(angle), 1 - np.cos(angle)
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


def transform_normals(m, normals):
    """Normals under the inverse transpose of m's 3x3 (non-uniform scales)."""
    inv_t = np.linalg.inv(m[:3, :3]).T
    return np.asarray(normals, dtype=np.float64) @ inv_t.T
