"""A scene's arrays on the device, uploaded once and reused by every render of that scene."""
import numpy as np

from . import layout
from .buffers import upload


def material_table(materials):
    """(n,) MATERIAL records; emissive.w holds the specular exponent."""
    table = np.zeros(len(materials), layout.MATERIAL)
    for i, m in enumerate(materials):
        table[i]["ambient"][:3] = m.ambient
        table[i]["diffuse"][:3] = m.diffuse
        table[i]["specular"][:3] = m.specular
        table[i]["emissive"][:3] = m.emissive
        table[i]["emissive"][3] = m.exponent
    return table


def host_arrays(scene):
    """The arrays uploaded for ``scene`` (also what the numpy twins of the stages read)."""
    n_v = scene.n_vertices
    pos = np.zeros((n_v, 4), np.float32)
    pos[:, :3] = scene.positions - scene.origin        # float64 difference, then float32
    pos[:, 3] = 1.0
    nrm = np.zeros((n_v, 4), np.float32)
    nrm[:, :3] = scene.normals
    tri_in = np.zeros(scene.n_triangles, layout.TRI_IN)
    tri_in["v"] = scene.triangles
    tri_in["material"] = scene.triangle_material
    flags = np.where(scene.triangle_cull, layout.TRI_FLAG_CULL_BACK, 0).astype(np.uint8)
    return {"pos_local": pos, "normal_local": nrm,
            "vert_material": scene.vertex_material.astype(np.int32), "tri_in": tri_in,
            "tri_flags": flags, "materials": material_table(scene.materials)}


class DeviceScene:
    def __init__(self, context, scene):
        self.n_vertices = scene.n_vertices
        self.n_triangles = scene.n_triangles
        self.origin = scene.origin
        self.any_two_sided = bool(self.n_triangles and not scene.triangle_cull.all())
        arrays = host_arrays(scene)
        for name, arr in arrays.items():
            setattr(self, name, upload(context, arr))
        self.uploads = 1
