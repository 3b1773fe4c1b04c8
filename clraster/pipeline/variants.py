"""The one table of compile-time kernel options.

A render picks a :class:`Variant` (what the scene and the options use; made by
``clraster.pipeline.frame_plan.plan_frame`` together with the uniforms); each stage compiles
only with the options it reads (``Stage.OPTIONS``, checked against its kernel source by the
tests), so a change of shading mode rebuilds neither the binning nor the raster kernel.  The
codes of enumerated options come from the choices of :class:`clraster.RenderOptions` and reach
the kernels as named #defines (:func:`enum_defines`).  Builds are cached per context (and
across processes by PoCL).
"""
from dataclasses import field, fields, make_dataclass

from .. import options as _opt
from ..errors import KernelBuildError


def _codes(choices):
    """{choice: its C code}: the position in the option's choices."""
    return {name: code for code, name in enumerate(choices)}


#: the C code of each choice; the kernels see them as named #defines (see :func:`enum_defines`)
SHADING = _codes(_opt.SHADING_CHOICES)
PROJECTION = _codes(_opt.PROJECTION_CHOICES)
CULL = _codes(_opt.CULL_CHOICES)
TEXTURE_FILTER = _codes(_opt.TEXTURE_FILTER_CHOICES)
INTERPOLATION = _codes(_opt.INTERPOLATION_CHOICES)
DEPTH_FORMAT = _codes(_opt.DEPTH_FORMAT_CHOICES)
DEPTH_BITS = {"int24": 24, "int16": 16}
SSAA_FACTOR = {1: 1, 4: 2, 16: 4}          # samples per pixel -> supersampling per axis
#: option name in the kernels -> its table of codes, for the #defines NAME_CHOICE
ENUMS = {"SHADING": SHADING, "PROJECTION": PROJECTION, "CULL": CULL,
         "TEXTURE_FILTER": TEXTURE_FILTER, "INTERPOLATION": INTERPOLATION,
         "DEPTH_FORMAT": DEPTH_FORMAT}


#: what the kernels are specialised on beyond the compiled RenderOptions fields
#: (name, type, default, meaning)
KERNEL_FEATURES = (
    ("num_dir_lights", int, 1, "directional lights in the light table"),
    ("num_point_lights", int, 0, "point lights, after the directional ones"),
    ("num_spot_lights", int, 0, "spot lights, after the point lights"),
    ("light_masks", bool, False, "lights scoped by Separators: per-triangle masks"),
    ("textures", bool, False, "some triangle is textured"),
    ("vertex_materials", bool, False, "the diffuse colour varies per vertex (PER_VERTEX)"),
    ("two_sided", bool, True, "back faces survive culling, lit with the flipped normal"),
    ("setup_fp64", bool, True, "setup's plane arithmetic in double (cl_khr_fp64)"),
    ("transparency", bool, False, "some triangle blends: fragment lists, resolved in shade"),
    ("alpha_test", bool, False, "some triangle has a cut-out texture: raster tests alpha"),
)


def _variant_fields():
    """The RenderOptions fields marked compiled (projection resolved: never None), then the
    kernel features."""
    out = []
    for f in fields(_opt.RenderOptions):
        if f.metadata["compiled"]:
            default = f.default if f.default is not None else f.metadata["choices"][0]
            out.append((f.name, f.metadata["kind"], field(default=default)))
    return out + [(name, kind, field(default=default)) for name, kind, default, _ in
                  KERNEL_FEATURES]


#: One compiled kernel variant: every RenderOptions field marked compiled, and the
#: KERNEL_FEATURES, as a frozen dataclass (made from those tables, so no name is restated)
Variant = make_dataclass("Variant", _variant_fields(), frozen=True, namespace={
    "__doc__": "The compile-time settings of one kernel build: the compiled RenderOptions "
               "fields (the projection resolved) and the scene features of KERNEL_FEATURES.",
    "__module__": __name__})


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
    "SSAA_FACTOR": lambda v: SSAA_FACTOR[v.samples],
    "TRANSPARENCY": lambda v: int(bool(v.transparency)),
    "ALPHA_TEST": lambda v: int(bool(v.alpha_test)),
}

def defines(variant, used):
    """{name: int} of the options in ``used`` (a stage's OPTIONS) for ``variant``; a stage's
    kernels see only those (tests/test_options.py checks each stage reads exactly them)."""
    unknown = set(used) - set(OPTIONS)
    if unknown:
        raise KernelBuildError(f"no kernel option {sorted(unknown)}; the options are "
                               + ", ".join(OPTIONS))
    return {name: OPTIONS[name](variant) for name in OPTIONS if name in used}


def enum_defines():
    """{NAME_CHOICE: code} for the choices of every enumerated option (DEPTH_FORMAT_INT16,
    SHADING_PHONG, ...): the kernels compare options with these names, never with numbers."""
    return {f"{name}_{choice.upper()}": code for name, table in ENUMS.items()
            for choice, code in table.items()}
