"""Sizes, the fixed-point format and the structs shared by the host and the kernels.

This module is the single source of truth: :func:`c_header` turns it into the C text that is
prepended to every kernel program, so no size or struct layout is written twice.

Fixed-point screen coordinates (the range argument)
---------------------------------------------------
Vertices snap to a grid of ``1 / SUBPIXEL_SCALE`` pixel (8 bits, as Direct3D and llvmpipe).
Setup clips every triangle to the guard band: a snapped vertex lies at most ``GUARD_BAND_PX``
pixels from the viewport centre, and the viewport is at most ``MAX_VIEWPORT_PX`` wide, so

    |x_px| < GUARD_BAND_PX + MAX_VIEWPORT_PX / 2 <= 2**14        (a little more after clipping
    |x_subpx| < 2**23                                             rounding: we allow 2x slack)

Edge functions E = A*x + B*y + C are evaluated in 64-bit integers with
|A|, |B| < 2**24 (differences of two coordinates), |A*x|, |B*y|, |C| < 2**47, hence
|E| < 2**49, far inside int64.  Twice the triangle area (the same determinant) is < 2**49 and so
exact in a double.  Float32 represents |x_px| < 2**14 with a step of 2**-10 px, finer than the
grid, so snapping a clipped vertex loses nothing.
"""
import numpy as np

from .scene.transparency import ALPHA_TEST_THRESHOLD

SUBPIXEL_BITS = 8                            # the default and the most the range proof allows;
SUBPIXEL_BITS_CHOICES = (4, 8)               # a variant may choose fewer (Vulkan's minimum 4)
SUBPIXEL_SCALE = 1 << SUBPIXEL_BITS
SUBPIXEL_HALF = SUBPIXEL_SCALE // 2          # pixel centre offset, in subpixels

TILE_LOG2 = 4
TILE_PX = 1 << TILE_LOG2                    # tiles are TILE_PX x TILE_PX; a raster row is one
                                            # OpenCL vector of TILE_PX lanes (8 or 16)
MAX_VIEWPORT_LOG2 = 13
MAX_VIEWPORT_PX = 1 << MAX_VIEWPORT_LOG2
GUARD_BAND_LOG2 = 13
GUARD_BAND_PX = 1 << GUARD_BAND_LOG2

NUM_CLIP_PLANES = 5                          # near + four guard-band planes
MAX_CLIP_VERTS = 3 + NUM_CLIP_PLANES         # each plane adds at most one vertex
MAX_SUBTRIS = MAX_CLIP_VERTS - 2             # fan of the clipped polygon

BIN_BATCH_MAX = 32                           # ordered binning: triangles split in <= this many
                                             # contiguous batches, one counter row per batch;
                                             # the (tile, batch) counters are n_tiles x batches
                                             # (scanned and read by both passes), so more
                                             # batches than the device has cores to keep busy
                                             # cost more than they spread: 256 took 11.7 ms,
                                             # 32 7.4 ms for the 1M sphere at 1920x1080
SCAN_CHUNK = 1024                            # elements summed by one work-item in a scan pass

TRI_FLAG_CULL_BACK = 1                       # TriIn.flags: solid shape with known ordering
TRI_FLAG_HIDDEN = 1 << 3                     # tri_flags: in an LOD level this view does not draw
SETUP_FLAG_BACKFACING = 1                    # TriSetup.ids[1]: seen from its back (two-sided)
TRI_FLAG_BLEND = 2                           # tri_flags: transparent (clraster.scene.
                                             # transparency decides): fragment lists
TRI_FLAG_ALPHA_TEST = 4                      # tri_flags: cut-out texture, drawn opaque where
                                             # its texel alpha >= ALPHA_TEST_THRESHOLD
TRI_FLAG_CLASSES = TRI_FLAG_BLEND | TRI_FLAG_ALPHA_TEST   # setup copies these bits into
                                                          # TriSetup.flags at the same places
MAX_FRAGMENTS_LOG2 = 28                      # transparent fragments of one frame: at most
MAX_FRAGMENTS = 1 << MAX_FRAGMENTS_LOG2      # 2 GiB of FRAGMENT records (and never more than
                                             # the device allocates in one buffer)

# Lines and points ride in the triangle records, after the scene's triangles: a segment is
# TriIn.v = (a, b, b), a point (a, a, a); tri_flags holds the primitive kind, and whether it
# is drawn unlit (no normals: the material's diffuse colour, VRML 1.0).
#
# The coverage rule (setup.cl builds it, raster.cl applies it, reference/ follows it): on
# snapped endpoints, a segment from its start v[0] to its end v[1] is x-major when
# |dx| >= |dy| (else y-major); an x-major segment covers one pixel in each column whose
# centre x lies in the half-open span from its start (included) to its end (excluded), the
# pixel holding the segment's point at that centre x: row floor(y_line(x_centre)); a
# y-major segment likewise per row, with x and y swapped.  Its ends follow the diamond-exit
# rule (as OpenGL): a start inside the diamond |x - x_centre| + |y - y_centre| < 1/2 of a
# pixel whose centre lies behind it adds that pixel (the segment leaves the diamond), an end
# inside the diamond of a pixel whose centre it has passed drops that pixel (the segment
# stops inside).  So in a polyline (each segment starting where the one before ends),
# whatever the axes of its segments, the pixel whose diamond holds a shared end is drawn
# exactly once, by the later segment, and segments of one major axis draw each column of
# the chain once, with no gap.  The span is the record's pixel box (raster tests it in x and
# y), the row (column) two edge functions: y_line - y_centre + 1/2 >= 0 and > -1/2.  A point
# covers the pixel holding its snapped position.  Zero-length segments (after snapping),
# and segments inside one diamond, draw nothing.  Supersampled by F per axis, lines and
# points stay one output pixel wide: F rendered pixels across (a point F x F), those whose
# centres lie in (p - F/2, p + F/2] of the segment's point p.
TRI_FLAG_LINE = 1 << 4                       # tri_flags: a segment, TriIn.v = (a, b, b)
TRI_FLAG_POINT = 1 << 5                      # tri_flags: a point, TriIn.v = (a, a, a)
TRI_FLAG_UNLIT = 1 << 6                      # tri_flags: the material's diffuse colour, unlit
SETUP_FLAG_UNLIT = 1 << 4                    # TriSetup.flags: shade takes the diffuse colour

if TILE_PX not in (8, 16):
    raise ValueError("TILE_PX must be 8 or 16: a raster row is one OpenCL vector")

_f4 = (np.float32, 4)
_i4 = (np.int32, 4)

#: One input triangle (scene → setup, shade).  Count: n_triangles.
TRI_IN = np.dtype([("v", np.int32, 3), ("material", np.int32),
                   ("texture", np.int32),          # index into TEXTURE_INFO, -1: none
                   ("light_mask", np.uint32)])     # bit i: light i of the table reaches it

#: Per-vertex result of the transform stage (transform → setup, shade).  Count: n_vertices.
VERTEX_OUT = np.dtype([
    ("clip_pos", _f4),       # homogeneous clip space
    ("view_pos", _f4),       # camera space (eye at the origin, looking down -Z)
    ("view_normal", _f4),    # unit normal in camera space (zero when the input was zero)
    ("color_front", _f4),    # Gouraud: lit colour, clamped to [0,1]
    ("color_back", _f4),     # Gouraud, two-sided: colour lit with the flipped normal
])

#: One rasterizable triangle (setup → bin, raster, shade).  Count: setup's counted total.
#: Laid out by who reads it: bytes 0-63 (one cache line) hold all that shade reads of a
#: record, bytes 64-127 all that bin reads; raster reads both lines, coarse the bounds and
#: the depth plane.  With small triangles each pixel or tile entry reads a different record,
#: so the lines a stage touches per record are what its loads cost.
TRI_SETUP = np.dtype([
    ("plane_dx", _f4),                                # d/dx_px of (l0/w, l1/w, l2/w, depth key)
    ("plane_dy", _f4),
    ("plane_c", _f4),                                 # value at ref_px
    ("ref_px", np.float32, 2),                        # x, y (pixels) where plane_c holds
    ("src_tri", np.int32),                            # source triangle
    ("flags", np.int32),                              # SETUP_FLAG_*
    ("edge_a", np.int32, 3), ("edge_b", np.int32, 3),  # dE/dx, dE/dy per edge (subpx)
    ("edge_c", np.int64, 3),                          # E at subpx (0,0), fill-rule bias in
    ("bbox_px", _i4),                                 # x0, y0, x1, y1: pixel centres, inclusive
    ("flat_color", _f4),                              # flat shading: colour lit at the centroid
])

#: Per-frame parameters (host → every stage), a __constant buffer.
FRAME_UNIFORMS = np.dtype([
    ("clip_from_local", np.float32, (4, 4)),   # rows of the 4x4 matrix, local (scene origin) → clip
    ("view_from_local", np.float32, (4, 4)),   # rows, local → camera space
    ("viewport", _f4),             # width_px, height_px, guard_x_ndc, guard_y_ndc
    ("depth", _f4),                # near, far, far plane as reversed key (clipping), I_a
    ("depth_format", _f4),         # far key in the variant's depth format, quantisation
                                   # steps (2^bits - 1, integer formats), unused, unused
])

#: A light in camera space; the table holds directional, then point, then spot lights.
LIGHT = np.dtype([
    ("color", _f4),                # intensity * colour; .w: spot exponent 128 * dropOffRate
    ("vector", _f4),               # directional: unit vector towards the light; else position
    ("spot", _f4),                 # spot: unit direction the light travels, .w cos(cutOffAngle)
])

#: Where each texture's texels lie in the texel buffer (uchar4, rows bottom-up).
TEXTURE_INFO = np.dtype([
    ("offset", np.int32), ("width", np.int32), ("height", np.int32),
    ("flags", np.int32),           # TEXTURE_FLAG_*
    ("levels", np.int32),          # mip levels stored from offset on: level k is
                                   # max(1, width >> k) x max(1, height >> k), 2x2 box filtered
])
TEXTURE_FLAG_CLAMP_S = 1
TEXTURE_FLAG_CLAMP_T = 2
TEXTURE_FLAG_INTENSITY = 4         # 1 or 2 components: modulate by intensity only

#: A material; emissive.w carries the specular exponent m = 128 * shininess, diffuse.w the
#: transparency t in [0, 1] (opacity 1 - t).
MATERIAL = np.dtype([
    ("ambient", _f4), ("diffuse", _f4), ("specular", _f4), ("emissive", _f4),
])

#: One transparent fragment (fragments → shade): a pixel's list is sorted in place by shade.
#: Count: the frame's fragment total (offsets per pixel from the fragment count pass).
FRAGMENT = np.dtype([("depth_key", np.float32),   # raster's key: larger is nearer
                     ("setup", np.int32)])        # index of the TriSetup record

STRUCTS = {"TriIn": TRI_IN, "VertexOut": VERTEX_OUT, "TriSetup": TRI_SETUP,
           "FrameUniforms": FRAME_UNIFORMS, "Light": LIGHT, "Material": MATERIAL,
           "TextureInfo": TEXTURE_INFO, "Fragment": FRAGMENT}

_C_SCALARS = {np.dtype(np.float32): "float", np.dtype(np.int32): "int",
              np.dtype(np.int64): "long", np.dtype(np.uint32): "uint"}


def _c_field(name, sub):
    base, shape = sub.base, sub.shape
    cname = _C_SCALARS[base]
    if shape == ():
        return f"{cname} {name};"
    if len(shape) == 1 and shape[0] in (2, 4):
        return f"{cname}{shape[0]} {name};"
    if len(shape) == 1 and shape[0] == 3:
        return f"{cname} {name}[3];"
    if len(shape) == 2 and shape[1] == 4:
        return f"{cname}4 {name}[{shape[0]}];"
    raise TypeError(f"no C spelling for field {name} of shape {shape}")


def c_struct(name, dtype):
    """C declaration of a numpy struct dtype (fields in order; layouts checked on the device)."""
    fields = "\n".join("    " + _c_field(f, dtype.fields[f][0]) for f in dtype.names)
    return f"typedef struct {{\n{fields}\n}} {name};\n"


def constants():
    """The #defines every kernel sees."""
    return {
        "TILE_LOG2": TILE_LOG2, "TILE_PX": TILE_PX,
        "MAX_CLIP_VERTS": MAX_CLIP_VERTS, "SCAN_CHUNK": SCAN_CHUNK,
        "TRI_FLAG_CULL_BACK": TRI_FLAG_CULL_BACK, "TRI_FLAG_HIDDEN": TRI_FLAG_HIDDEN,
        "SETUP_FLAG_BACKFACING": SETUP_FLAG_BACKFACING,
        "TRI_FLAG_BLEND": TRI_FLAG_BLEND, "TRI_FLAG_ALPHA_TEST": TRI_FLAG_ALPHA_TEST,
        "TRI_FLAG_CLASSES": TRI_FLAG_CLASSES,
        "ALPHA_TEST_THRESHOLD": f"{ALPHA_TEST_THRESHOLD!r}f",   # scene.transparency's
        "TRI_FLAG_LINE": TRI_FLAG_LINE, "TRI_FLAG_POINT": TRI_FLAG_POINT,
        "TRI_FLAG_UNLIT": TRI_FLAG_UNLIT, "SETUP_FLAG_UNLIT": SETUP_FLAG_UNLIT,
        "TEXTURE_FLAG_CLAMP_S": TEXTURE_FLAG_CLAMP_S, "TEXTURE_FLAG_CLAMP_T": TEXTURE_FLAG_CLAMP_T,
        "TEXTURE_FLAG_INTENSITY": TEXTURE_FLAG_INTENSITY,
    }


def c_header():
    """Generated C text: constants and struct layouts, prepended to every program."""
    lines = ["/* generated by clraster.layout: do not edit */",
             "#pragma OPENCL FP_CONTRACT OFF"]
    lines += [f"#define {k} {v}" for k, v in constants().items()]
    lines += [f"typedef float{TILE_PX} row_float;", f"typedef int{TILE_PX} row_int;",
              f"typedef long{TILE_PX} row_long;",
              f"#define vload_row vload{TILE_PX}", f"#define vstore_row vstore{TILE_PX}",
              f"#define convert_row_int convert_int{TILE_PX}",
              f"#define convert_row_float convert_float{TILE_PX}",
              f"#define convert_row_long convert_long{TILE_PX}"]
    # lane index 0..TILE_PX-1 as a vector literal
    lanes = ", ".join(str(i) for i in range(TILE_PX))
    lines.append(f"#define ROW_LANES ((row_int)({lanes}))")
    lines += [c_struct(n, d) for n, d in STRUCTS.items()]
    return "\n".join(lines) + "\n"
