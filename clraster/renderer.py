"""The public renderer: device selection, cached programs and scene buffers, one render call."""
import weakref
from dataclasses import dataclass
from typing import Any, Dict, Optional

import numpy as np

from .device import select_device
from .errors import DeviceError, RenderOptionError
from .options import RenderOptions
from . import layout
from .pipeline.bin import Bins, BinStage
from .pipeline.buffers import upload
from .pipeline.device_scene import DeviceScene
from .pipeline.fragments import Fragments, FragmentStage
from .pipeline.frame_plan import FramePlan, SceneFeatures, plan_frame
from .pipeline.program import ProgramCache
from .pipeline.raster import RasterStage
from .pipeline.resolve import ResolveStage
from .pipeline.scan import ScanStage
from .pipeline.setup import SetupStage
from .pipeline.shade import ShadeStage
from .pipeline.transform import TransformStage
from .scene.model import Scene

#: the statistics a Frame carries (``Frame.stats``), read from the stage buffers
FRAME_STATS = ("n_triangles", "n_setup", "n_bin_entries", "n_batches", "near", "far",
               "variant", "n_blended", "lod_levels")


@dataclass
class Frame:
    """A rendered image.

    color (H, W, 3) uint8, row 0 at the top; depth (H, W) float32 distance along the view
    axis, inf where nothing was drawn; triangle_id (H, W) int32 index into the scene's
    triangles, -1 where nothing was drawn (a line reports n_triangles + its index into
    scene.lines, a point n_triangles + n_lines + its index into scene.points); stats:
    counts from the pipeline stages."""
    color: np.ndarray
    depth: np.ndarray
    triangle_id: np.ndarray
    stats: Dict[str, Any]

    def save(self, path: str, depth_out: Optional[str] = None, id_out: Optional[str] = None,
             ascii: bool = False) -> None:
        """Write the image (format by extension: .ppm, .png; .jpg etc. with Pillow) and, when
        given, the depth map (.pgm or .npy) and triangle ids (.npy); see clraster.images.output."""
        from .images.output import frame_files, write_files
        write_files(frame_files(self, path, depth_out, id_out, ascii), make_dirs=False)

    def _repr_png_(self):
        """Notebooks (IPython, Jupyter) display a Frame as its image."""
        from .images.png import encode_png
        return encode_png(self.color)


class Renderer:
    """Renders :class:`clraster.Scene` objects on one OpenCL device.

    device: None (PoCL's CPU device when present, else the first device), "P:D" indices as in
    PYOPENCL_CTX, or a substring of the device name.  Programs are built once per variant;
    each scene's buffers are uploaded once and reused while the scene object lives."""

    def __init__(self, device: Optional[str] = None):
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
        self.fragments = FragmentStage(self.context, self.programs, scan,
                                       dev.max_mem_alloc_size)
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

    def features(self, scene) -> SceneFeatures:
        """What ``scene`` uses that the kernels specialise on (from its device buffers)."""
        ds = self.device_scene(scene)
        return SceneFeatures(light_masks=ds.light_masks, textures=ds.textures,
                             vertex_materials=ds.vertex_materials,
                             any_two_sided=ds.any_two_sided,
                             transparency=ds.transparency, alpha_test=ds.alpha_test)

    def plan(self, scene, width, height, camera=None, options=None,
             **overrides) -> FramePlan:
        """The kernel variant and uniforms a render of ``scene`` would run (see
        :func:`clraster.pipeline.frame_plan.plan_frame`)."""
        if not isinstance(scene, Scene):
            raise RenderOptionError(f"scene {scene!r:.80}: give a clraster.Scene "
                                    "(clraster.load(path) makes one)")
        opts = _options(options, overrides)
        return plan_frame(opts, scene, self.features(scene), _size(width, "width"),
                          _size(height, "height"), camera, self.fp64)

    def render(self, scene, width: int = 640, height: int = 480, *, camera=None,
               options: Optional[RenderOptions] = None, **overrides: Any) -> "Frame":
        """Render ``scene`` to a :class:`Frame` of ``width`` x ``height`` pixels.

        camera: a PerspectiveCamera or OrthographicCamera (default: the scene's first, else
        one framing its bounds).  options: a :class:`clraster.RenderOptions`; ``overrides``
        are its field names (shading="flat", samples=4, ...) and change single fields of
        ``options`` (or of the defaults).  Every setting, its choices and its default:
        ``clraster.RenderOptions`` and ``clraster render --help``."""
        import pyopencl as cl
        st = self.run_stages(scene, width, height, camera=camera, options=options,
                             **overrides)
        height, width = st.plan.out_height, st.plan.out_width
        rgba = np.empty((height, width, 4), np.uint8)
        depth = np.empty((height, width), np.float32)
        tri_id = np.empty((height, width), np.int32)
        cl.enqueue_copy(self.queue, rgba, st.color)
        cl.enqueue_copy(self.queue, depth, st.depth)
        cl.enqueue_copy(self.queue, tri_id, st.tri_id)
        self.queue.finish()
        stats = {k: getattr(st, k) for k in FRAME_STATS}
        return Frame(np.ascontiguousarray(rgba[:, :, :3]), depth, tri_id, stats)

    def run_stages(self, scene, width, height, *, camera=None, options=None,
                   **overrides) -> "StageBuffers":
        """Run every stage and return its device buffers and counts without reading them
        back (the kernel tests compare each buffer with the numpy twin of its stage)."""
        plan = self.plan(scene, width, height, camera, options, **overrides)
        variant, params = plan.variant, plan.params
        width, height = plan.width, plan.height
        # the LOD levels this view draws (their own flags), then the light slots
        ds = self.device_scene(scene).with_lod_levels(plan.lod_levels)
        if plan.light_slots is not None:        # the generic kernel's padded light table
            ds = ds.with_light_slots(plan.light_slots)
        q = self.queue
        uniforms = upload(self.context, params.uniforms)
        lights = upload(self.context, params.lights)
        tiles_x = -(-width // layout.TILE_PX)
        tiles_y = -(-height // layout.TILE_PX)

        verts = self.transform.run(q, variant, ds, uniforms, lights)
        tris, n_setup = self.setup.run(q, variant, ds, verts, uniforms, lights)
        bins = self.bin.run(q, variant, tris, n_setup, tiles_x, tiles_y)
        depth_key, vis_tri = self.raster.run(q, variant, tris, bins, tiles_x, tiles_y,
                                             width, height, uniforms, ds)
        frags = self.fragments.run(q, variant, tris, bins, tiles_x, tiles_y, width, height,
                                   uniforms, depth_key, ds.name)
        color_b, depth_b, id_b = self.shade.run(q, variant, ds, tris, verts, uniforms, lights,
                                                depth_key, vis_tri, frags, width, height)
        if plan.out_width != width or plan.out_height != height:
            color_b, depth_b, id_b = self.resolve.run(q, variant, color_b, depth_b, id_b,
                                                      plan.out_width, plan.out_height)
        return StageBuffers(plan, ds, uniforms, lights, verts, tris, n_setup, bins, depth_key,
                            vis_tri, color_b, depth_b, id_b, tiles_x, tiles_y, frags)

    def read(self, buf, dtype, count):
        """Copy ``count`` elements of ``dtype`` from a device buffer (tests, debugging)."""
        import pyopencl as cl
        out = np.empty(int(count), dtype)
        if out.size:
            cl.enqueue_copy(self.queue, out, buf)
        return out


@dataclass
class StageBuffers:
    """What :meth:`Renderer.run_stages` leaves on the device, stage by stage.

    plan: the FramePlan (options, variant, uniforms); scene_buffers: the DeviceScene;
    uniforms, lights: the per-frame buffers; verts: VertexOut per vertex (transform); tris,
    n_setup: TriSetup records (setup); bins: :class:`Bins` (bin); depth_key, vis_tri: float32
    key and int32 setup index per rendered pixel (raster); color, depth, tri_id: RGBA8, view
    depth and source triangle per output pixel (shade, then resolve when supersampled);
    tiles_x, tiles_y: the tile grid of the rendered (supersampled) size; fragments: the
    transparent fragments per rendered pixel (:class:`Fragments`; sorted by shade)."""
    plan: FramePlan
    scene_buffers: DeviceScene
    uniforms: Any
    lights: Any
    verts: Any
    tris: Any
    n_setup: int
    bins: Bins
    depth_key: Any
    vis_tri: Any
    color: Any
    depth: Any
    tri_id: Any
    tiles_x: int
    tiles_y: int
    fragments: Fragments = None

    @property
    def params(self):
        return self.plan.params

    @property
    def variant(self):
        return self.plan.variant

    @property
    def n_triangles(self) -> int:
        return self.scene_buffers.n_triangles

    @property
    def n_bin_entries(self) -> int:
        return self.bins.n_entries

    @property
    def n_batches(self) -> int:
        return self.bins.n_batches

    @property
    def n_blended(self) -> int:
        """Transparent fragments blended over the opaque surfaces (all pixels)."""
        return self.fragments.n_fragments if self.fragments is not None else 0

    @property
    def lod_levels(self):
        """The child each LOD of the scene draws (-1: in a level not drawn); see FramePlan."""
        return self.plan.lod_levels

    @property
    def near(self) -> float:
        return self.plan.params.near

    @property
    def far(self) -> float:
        return self.plan.params.far


def _options(options, overrides) -> RenderOptions:
    """``options`` (a RenderOptions, or None for the defaults) with ``overrides`` applied."""
    if options is not None and not isinstance(options, RenderOptions):
        raise RenderOptionError(f"options {type(options).__name__}: give a "
                                "clraster.RenderOptions (or keyword arguments)")
    return RenderOptions.from_mapping(overrides, base=options)


def _size(value, name) -> int:
    """An image side as an int, or a RenderOptionError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, (float, np.floating)) and np.isfinite(value) and value == int(value):
            return int(value)
        raise RenderOptionError(f"{name} {value!r}: give a whole number of pixels")
    return int(value)
