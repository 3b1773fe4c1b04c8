"""The public renderer: device selection, cached programs and scene buffers, one render call."""
import weakref
from dataclasses import dataclass

import numpy as np

from .device import select_device
from .errors import DeviceError, RenderOptionError
from .pipeline import layout
from .pipeline.bin import BinStage
from .pipeline.buffers import upload
from .pipeline.device_scene import DeviceScene
from .pipeline.frame_setup import frame_params
from .pipeline.program import ProgramCache
from .pipeline.raster import RasterStage
from .pipeline.resolve import ResolveStage
from .pipeline.scan import ScanStage
from .pipeline.setup import SetupStage
from .pipeline.shade import ShadeStage
from .pipeline.transform import TransformStage
from .pipeline.variants import (CULL, DEPTH_FORMAT, INTERPOLATION, SAMPLES, SHADING,
                                 TEXTURE_FILTER, Variant)


#: light slots of the generic kernel: directional, point, spot
GENERIC_LIGHTS = (4, 4, 4)


@dataclass
class Frame:
    """A rendered image.

    color (H, W, 3) uint8, row 0 at the top; depth (H, W) float32 distance along the view
    axis, inf where nothing was drawn; triangle_id (H, W) int32 index into the scene's
    triangles, -1 where nothing was drawn; stats: counts from the pipeline stages."""
    color: np.ndarray
    depth: np.ndarray
    triangle_id: np.ndarray
    stats: dict

    def save(self, path, depth_out=None, id_out=None, ascii=False):
        """Write the image (format by extension: .ppm, .png; .jpg etc. with Pillow) and, when
        given, the depth map (.pgm or .npy) and triangle ids (.npy); see clraster.output."""
        from .output import frame_files, write_files
        write_files(frame_files(self, path, depth_out, id_out, ascii), make_dirs=False)

    def _repr_png_(self):
        """Notebooks (IPython, Jupyter) display a Frame as its image."""
        from .png import encode_png
        return encode_png(self.color)


class Renderer:
    """Renders :class:`clraster.Scene` objects on one OpenCL device.

    device: None (PoCL's CPU device when present, else the first device), "P:D" indices as in
    PYOPENCL_CTX, or a substring of the device name.  Programs are built once per variant;
    each scene's buffers are uploaded once and reused while the scene object lives."""

    def __init__(self, device=None):
        import pyopencl as cl
        dev = select_device(device)
        try:
            self.context = cl.Context([dev])
        except cl.Error as exc:
            raise DeviceError(f"cannot open OpenCL device {dev.name!r}: {exc}") from None
        self.device = dev
        self.queue = cl.CommandQueue(self.context)
        self.programs = ProgramCache(self.context)
        self.programs.check_layout(self.queue)
        self.fp64 = "cl_khr_fp64" in dev.extensions
        scan = ScanStage(self.context, self.programs)
        self.transform = TransformStage(self.context, self.programs)
        self.setup = SetupStage(self.context, self.programs, scan)
        self.bin = BinStage(self.context, self.programs, scan)
        self.raster = RasterStage(self.context, self.programs)
        self.shade = ShadeStage(self.context, self.programs)
        self.resolve = ResolveStage(self.context, self.programs)
        self._scenes = weakref.WeakKeyDictionary()
        #: scenes uploaded to the device by this renderer; with ``programs.builds`` it shows
        #: what a run of many frames re-did (a turntable: 1 upload, no build after frame 1)
        self.uploads = 0

    def device_scene(self, scene):
        ds = self._scenes.get(scene)
        if ds is None:
            ds = DeviceScene(self.context, scene)
            self._scenes[scene] = ds
            self.uploads += 1
        return ds

    def variant(self, scene, shading, projection, cull, params, attenuation,
                texture_filter="mipmap", quality=None):
        if shading not in SHADING:
            raise RenderOptionError(f"shading {shading!r}: use flat, gouraud or phong")
        if cull not in CULL:
            raise RenderOptionError(f"cull {cull!r}: use auto, back or none")
        if texture_filter not in TEXTURE_FILTER:
            raise RenderOptionError(f"texture_filter {texture_filter!r}: use nearest, bilinear or mipmap")
        q = dict(quality or {})
        bits = int(q.get("subpixel_bits", layout.SUBPIXEL_BITS))
        if bits not in layout.SUBPIXEL_BITS_CHOICES:
            raise RenderOptionError(f"subpixel_bits {bits}: use one of {layout.SUBPIXEL_BITS_CHOICES}")
        if q.get("interpolation", "perspective") not in INTERPOLATION:
            raise RenderOptionError(f"interpolation {q['interpolation']!r}: use perspective or affine")
        if q.get("depth_format", "reversed") not in DEPTH_FORMAT:
            raise RenderOptionError(f"depth_format {q['depth_format']!r}: use one of "
                                    + ", ".join(DEPTH_FORMAT))
        ds = self.device_scene(scene)
        two_sided = cull == "none" or (cull == "auto" and ds.any_two_sided)
        features = dict(light_masks=ds.light_masks, textures=ds.textures,
                        vertex_materials=ds.vertex_materials, two_sided=two_sided,
                        interpolation=q.get("interpolation", "perspective"),
                        depth_format=q.get("depth_format", "reversed"),
                        fast_math=bool(q.get("fast_math", False)))
        if q.get("generic"):         # every feature on, decided at run time
            features = dict(light_masks=True, textures=True, vertex_materials=True,
                            two_sided=True)
        return Variant(shading=shading, projection=params.projection, cull=cull,
                       num_dir_lights=params.n_dir, num_point_lights=params.n_point,
                       num_spot_lights=params.n_spot, texture_filter=texture_filter,
                       attenuation=bool(attenuation), subpixel_bits=bits,
                       samples=int(q.get("samples", 1)), setup_fp64=self.fp64, **features)

    def render(self, scene, width=640, height=480, shading="phong", near=None, far=None,
               ambient=0.2, cull="auto", camera=None, projection=None, attenuation=False,
               headlight=True, texture_filter="mipmap", subpixel_bits=8,
               interpolation="perspective", depth_format="reversed", fast_math=False,
               generic=False, samples=1):
        """Render ``scene`` to a :class:`Frame` of ``width`` x ``height`` pixels.

        shading: flat | gouraud | phong; projection: None (the camera's), perspective or
        parallel; cull: auto (back faces of solid shapes with known ordering), back (every
        back face) or none; near/far: clip distances (default: from the scene's bounds);
        ambient: I_a of eq. 18; attenuation: point lights fall off as 1/d^2 (course text);
        headlight: add a light along the view when the scene has none; texture_filter:
        nearest, bilinear or mipmap (trilinear).  Quality settings, each a compiled kernel
        variant: subpixel_bits 8 or 4; interpolation perspective or affine (the course
        text's); depth_format reversed (float32 near/w), zw (float32 z/w), int24, int16 or
        view_z (the course text's naive Z-buffer); fast_math (-cl-fast-relaxed-math and an
        approximate specular power); samples: 1, 4 or 16 per pixel (supersampling, then a
        box filter; depth and triangle id of the nearest sample).  generic: use a kernel that handles every feature at
        run time instead of the one specialised to this scene (for measuring what
        specialisation saves)."""
        import pyopencl as cl
        width, height = int(width), int(height)
        st = self.run_stages(scene, width, height, shading, near, far, ambient, cull, camera,
                             projection, attenuation, headlight, texture_filter,
                             dict(subpixel_bits=subpixel_bits, interpolation=interpolation,
                                  depth_format=depth_format, fast_math=fast_math,
                                  generic=generic, samples=samples))
        rgba = np.empty((height, width, 4), np.uint8)
        depth = np.empty((height, width), np.float32)
        tri_id = np.empty((height, width), np.int32)
        cl.enqueue_copy(self.queue, rgba, st["color"])
        cl.enqueue_copy(self.queue, depth, st["depth"])
        cl.enqueue_copy(self.queue, tri_id, st["tri_id"])
        self.queue.finish()
        stats = {k: st[k] for k in ("n_triangles", "n_setup", "n_bin_entries", "n_batches",
                                    "near", "far", "variant")}
        return Frame(np.ascontiguousarray(rgba[:, :, :3]), depth, tri_id, stats)

    def run_stages(self, scene, width, height, shading="phong", near=None, far=None,
                   ambient=0.2, cull="auto", camera=None, projection=None, attenuation=False,
                   headlight=True, texture_filter="mipmap", quality=None):
        """Run every stage and return its device buffers and counts without reading them
        back (the kernel tests compare each buffer with the numpy twin of its stage)."""
        quality = quality or {}
        samples = int(quality.get("samples", 1))
        if samples not in SAMPLES:
            raise RenderOptionError(f"samples {samples}: use 1, 4 or 16")
        factor = {1: 1, 4: 2, 16: 4}[samples]
        out_width, out_height = width, height
        width, height = width * factor, height * factor
        if max(width, height) > layout.MAX_VIEWPORT_PX:
            raise RenderOptionError(f"{out_width}x{out_height} with {samples} samples renders "
                                    f"{width}x{height}, past {layout.MAX_VIEWPORT_PX} px")
        params = frame_params(scene, width, height, camera, projection, near, far, ambient,
                              headlight, quality.get("depth_format", "reversed"),
                              GENERIC_LIGHTS if quality.get("generic") else None)
        ds = self.device_scene(scene)
        variant = self.variant(scene, shading, projection, cull, params, attenuation,
                               texture_filter, quality)
        q = self.queue
        uniforms = upload(self.context, params.uniforms)
        lights = upload(self.context, params.lights)
        tiles_x = -(-width // layout.TILE_PX)
        tiles_y = -(-height // layout.TILE_PX)

        verts = self.transform.run(q, variant, ds, uniforms, lights)
        tris, n_setup = self.setup.run(q, variant, ds, verts, uniforms, lights)
        bins = self.bin.run(q, variant, tris, n_setup, tiles_x, tiles_y)
        depth_key, vis_tri = self.raster.run(q, variant, tris, bins, tiles_x, tiles_y,
                                             width, height, uniforms)
        color_b, depth_b, id_b = self.shade.run(q, variant, ds, tris, verts, uniforms, lights,
                                                depth_key, vis_tri, width, height)
        if samples > 1:
            color_b, depth_b, id_b = self.resolve.run(q, variant, color_b, depth_b, id_b,
                                                      out_width, out_height)
        return {"params": params, "variant": variant, "scene_buffers": ds,
                "uniforms": uniforms, "lights": lights, "verts": verts, "tris": tris,
                "bins": bins, "depth_key": depth_key, "vis_tri": vis_tri, "color": color_b,
                "depth": depth_b, "tri_id": id_b, "tiles": (tiles_x, tiles_y),
                "n_triangles": ds.n_triangles, "n_setup": n_setup, "n_bin_entries": bins[3],
                "n_batches": bins[2], "near": params.near, "far": params.far}

    def read(self, buf, dtype, count):
        """Copy ``count`` elements of ``dtype`` from a device buffer (tests, debugging)."""
        import pyopencl as cl
        out = np.empty(int(count), dtype)
        if out.size:
            cl.enqueue_copy(self.queue, out, buf)
        return out
