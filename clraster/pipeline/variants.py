"""The one table of compile-time kernel options.

A render picks a :class:`Variant` (what the scene and the options use); each stage compiles only
with the options it reads (``Stage.OPTIONS``), so a change of shading mode rebuilds neither the
binning nor the raster kernel.  Builds are cached per context (and across processes by PoCL).
"""
from dataclasses import dataclass

SHADING = {"flat": 0, "gouraud": 1, "phong": 2}
PROJECTION = {"perspective": 0, "parallel": 1}
CULL = {"none": 0, "auto": 1, "back": 2}
TEXTURE_FILTER = {"nearest": 0, "bilinear": 1, "mipmap": 2}   # mipmap: trilinear
INTERPOLATION = {"perspective": 0, "affine": 1}
DEPTH_FORMAT = {"reversed": 0, "zw": 1, "int24": 2, "int16": 3, "view_z": 4}
DEPTH_BITS = {"int24": 24, "int16": 16}
SAMPLES = (1, 4, 16)


@dataclass(frozen=True)
class Variant:
    shading: str = "phong"
    projection: str = "perspective"
    cull: str = "auto"
    num_dir_lights: int = 1
    num_point_lights: int = 0
    num_spot_lights: int = 0
    light_masks: bool = False          # lights scoped by Separator: per-triangle masks
    textures: bool = False
    texture_filter: str = "mipmap"
    vertex_materials: bool = False     # diffuse colour varies per vertex (PER_VERTEX binding)
    attenuation: bool = False
    subpixel_bits: int = 8
    interpolation: str = "perspective"
    depth_format: str = "reversed"
    fast_math: bool = False
    samples: int = 1                   # antialiasing: 1, 4 or 16 samples per pixel (SSAA)
    two_sided: bool = True
    setup_fp64: bool = True


#: option name -> (value as a C integer, from a Variant)
OPTIONS = {
    "SHADING": lambda v: SHADING[v.shading],
    "PROJECTION": lambda v: PROJECTION[v.projection],
    "CULL": lambda v: CULL[v.cull],
    "NUM_DIR_LIGHTS": lambda v: int(v.num_dir_lights),
    "NUM_POINT_LIGHTS": lambda v: int(v.num_point_lights),
    "NUM_SPOT_LIGHTS": lambda v: int(v.num_spot_lights),
    "LIGHT_MASKS": lambda v: int(bool(v.light_masks)),
    "TEXTURES": lambda v: int(bool(v.textures)),
    "TEXTURE_FILTER": lambda v: TEXTURE_FILTER[v.texture_filter],
    "VERTEX_MATERIALS": lambda v: int(bool(v.vertex_materials)),
    "ATTENUATION": lambda v: int(bool(v.attenuation)),
    "TWO_SIDED": lambda v: int(bool(v.two_sided)),
    "SETUP_FP64": lambda v: int(bool(v.setup_fp64)),
    "SUBPIXEL_BITS": lambda v: int(v.subpixel_bits),
    "INTERPOLATION": lambda v: INTERPOLATION[v.interpolation],
    "DEPTH_FORMAT": lambda v: DEPTH_FORMAT[v.depth_format],
    "FAST_MATH": lambda v: int(bool(v.fast_math)),
    "SSAA_FACTOR": lambda v: {1: 1, 4: 2, 16: 4}[v.samples],
}

#: what common.h needs defined when a stage does not use an option
NEUTRAL = {"SHADING": 0, "PROJECTION": 0, "CULL": 0, "NUM_DIR_LIGHTS": 0,
           "NUM_POINT_LIGHTS": 0, "NUM_SPOT_LIGHTS": 0, "LIGHT_MASKS": 0, "TEXTURES": 0,
           "TEXTURE_FILTER": 0, "VERTEX_MATERIALS": 0, "ATTENUATION": 0, "TWO_SIDED": 0,
           "SETUP_FP64": 0, "SUBPIXEL_BITS": 8, "INTERPOLATION": 0, "DEPTH_FORMAT": 0,
           "FAST_MATH": 0, "SSAA_FACTOR": 1}


def defines(variant, used):
    """{name: int} for every option; those not in ``used`` get a neutral value."""
    return {name: (OPTIONS[name](variant) if name in used else NEUTRAL[name]) for name in OPTIONS}
