"""The public renderer: device selection, cached programs and scene buffers, one render call."""
import functools
import time
import weakref
from dataclasses import dataclass
from typing import Any, Dict, Optional

import numpy as np

from .device import select_device
from .errors import DeviceError, RenderOptionError
from .options import RenderOptions
from . import layout
from .pipeline.bin import Bins, BinStage
from .pipeline.coarse import CoarseStage, TileLists
from .pipeline.buffers import upload
from .pipeline.device_scene import DeviceScene
from .pipeline.fragments import Fragments, FragmentStage
from .pipeline.frame_plan import FramePlan, SceneFeatures, plan_frame
from .pipeline.program import ProgramCache
from .pipeline.raster import RasterStage
from .pipeline.readback import ReadbackStage
from .pipeline.resolve import ResolveStage
from .pipeline.scan import ScanStage
from .pipeline.setup import SetupStage
from .pipeline.shade import ShadeStage
from .pipeline.transform import TransformStage
from .scene.model import Scene

#: the statistics a Frame carries (``Frame.stats``), read from the stage buffers
FRAME_STATS = ("n_triangles", "n_setup", "n_bin_entries", "n_batches", "near", "far",
               "variant", "n_blended", "lod_levels")


class Frame:
    """A rendered image.

    color (H, W, 3) uint8, row 0 at the top; depth (H, W) float32 distance along the view
    axis, inf where nothing was drawn; triangle_id (H, W) int32 index into the scene's
    triangles, -1 where nothing was drawn (a line reports n_triangles + its index into
    scene.lines, a point n_triangles + n_lines + its index into scene.points); stats:
    counts from the pipeline stages, and with
    the ``profile`` option ``stats["ms"]``: {stage: milliseconds} from OpenCL profiling
    events.  A frame from :meth:`Renderer.render` reads depth and triangle_id from the device
    when they are first used (its own device buffers: later renders do not touch them)."""

    def __init__(self, color, depth, triangle_id, stats: Dict[str, Any]):
        self._color, self._depth, self._triangle_id = color, depth, triangle_id
        self.stats = stats

    @property
    def color(self) -> np.ndarray:
        if isinstance(self._color, _PendingRead):
            self._color = self._color.result()
        return self._color

    @property
    def depth(self) -> np.ndarray:
        if isinstance(self._depth, _PendingRead):
            self._depth = self._depth.result()
        return self._depth

    @property
    def triangle_id(self) -> np.ndarray:
        if isinstance(self._triangle_id, _PendingRead):
            self._triangle_id = self._triangle_id.result()
        return self._triangle_id

    def __repr__(self):
        return f"Frame(stats={self.stats!r})"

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


class _PendingRead:
    """An image of a Frame still on the device: the colour copy already enqueued (``event``
    into ``host``), or a buffer handed over by its stage's pool (``buf``), read when first
    asked for and then given back to the pool (also when the frame goes unread)."""

    def __init__(self, queue, shape, dtype, event=None, host=None, buf=None, release=None):
        self.queue, self.shape, self.dtype = queue, shape, dtype
        self.event, self.host, self.buf = event, host, buf
        self._release = weakref.finalize(self, release, buf) if release else None

    def result(self) -> np.ndarray:
        import pyopencl as cl
        if self.event is not None:
            self.event.wait()
            return self.host
        out = np.empty(self.shape, self.dtype)
        cl.enqueue_copy(self.queue, out, self.buf)
        self._release()
        self.buf = None
        return out


class StageClock:
    """Per-stage device times of one frame from OpenCL profiling events: a marker enqueued
    after each stage; a stage's time runs from the previous marker's end to its own (on an
    in-order queue: its commands, and the waits on the host between them)."""

    def __init__(self, queue, enabled):
        import pyopencl as cl
        self.queue = queue
        self.marks = [("start", cl.enqueue_marker(queue))] if enabled else None

    def stage(self, name):
        """Mark the end of stage ``name`` (run by run_stages and render after each stage)."""
        import pyopencl as cl
        if self.marks is not None:
            self.marks.append((name, cl.enqueue_marker(self.queue)))

    def ms(self) -> Optional[Dict[str, float]]:
        """{stage: ms} in pipeline order (waits for the marked commands); None when off."""
        import pyopencl as cl
        if self.marks is None:
            return None
        cl.wait_for_events([ev for _, ev in self.marks])
        out = {}
        prev = self.marks[0][1].profile.end
        for name, ev in self.marks[1:]:
            end = ev.profile.end
            out[name] = out.get(name, 0.0) + (end - prev) * 1e-6
            prev = end
        return out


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
        # profiling on: the ``profile`` option reads marker times (StageClock); in order, so
        # a frame's pending colour copy completes before the next frame's kernels run
        self.queue = cl.CommandQueue(
            self.context, properties=cl.command_queue_properties.PROFILING_ENABLE)
        self.programs = ProgramCache(self.context)
        self.programs.check_layout(self.queue)
        self.fp64 = "cl_khr_fp64" in dev.extensions
        scan = ScanStage(self.context, self.programs)
        self.transform = TransformStage(self.context, self.programs)
        self.setup = SetupStage(self.context, self.programs, scan)
        self.bin = BinStage(self.context, self.programs, scan)
        self.coarse = CoarseStage(self.context, self.programs)
        self.raster = RasterStage(self.context, self.programs)
        self.fragments = FragmentStage(self.context, self.programs, scan,
                                       dev.max_mem_alloc_size)
        self.shade = ShadeStage(self.context, self.programs)
        self.resolve = ResolveStage(self.context, self.programs)
        self.readback = ReadbackStage(self.context, self.programs)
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
        t0 = time.perf_counter()
        st = self.run_stages(scene, width, height, camera=camera, options=options,
                             **overrides)
        height, width = st.plan.out_height, st.plan.out_width
        # colour: packed to RGB on the device and copied now without waiting (Frame.color
        # waits); depth and ids: read when first used, from buffers the frame takes over
        # from their stage's pool
        rgb = np.empty((height, width, 3), np.uint8)
        packed = self.readback.run(self.queue, st.variant, st.color, height * width)
        copied = cl.enqueue_copy(self.queue, rgb, packed, is_blocking=False)
        st.clock.stage("read colour")
        color = _PendingRead(self.queue, rgb.shape, np.uint8, event=copied, host=rgb)
        depth = self._keep(st.depth, (height, width), np.float32)
        tri_id = self._keep(st.tri_id, (height, width), np.int32)
        stats = {k: getattr(st, k) for k in FRAME_STATS}
        ms = st.clock.ms()
        if ms is not None:
            ms["frame (host)"] = 1e3 * (time.perf_counter() - t0)
            stats["ms"] = ms
        return Frame(color, depth, tri_id, stats)

    def _keep(self, buf, shape, dtype):
        """A pending read of ``buf``, a final image buffer of this frame: taken from the
        pool of the stage that wrote it so that later frames write elsewhere, or, when no
        such pool owns it, read now."""
        import pyopencl as cl
        for stage in (self.shade, self.resolve):
            name = stage.pool.take(buf)
            if name is not None:
                return _PendingRead(self.queue, shape, dtype, buf=buf,
                                    release=functools.partial(stage.pool.give_back, name))
        out = np.empty(shape, dtype)
        cl.enqueue_copy(self.queue, out, buf)
        return out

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
        clock = StageClock(q, plan.options.profile)

        verts = self.transform.run(q, variant, ds, uniforms, lights)
        clock.stage("transform")
        tris, n_setup = self.setup.run(q, variant, ds, verts, uniforms, lights)
        clock.stage("setup")
        bins = self.bin.run(q, variant, tris, n_setup, tiles_x, tiles_y)
        clock.stage("bin")
        lists = self.coarse.run(q, variant, tris, n_setup, bins, tiles_x, tiles_y, uniforms)
        clock.stage("coarse")
        depth_key, vis_tri = self.raster.run(q, variant, tris, n_setup, bins, lists, tiles_x,
                                             tiles_y, width, height, uniforms, ds)
        clock.stage("raster")
        frags = self.fragments.run(q, variant, tris, lists, tiles_x, tiles_y, width, height,
                                   uniforms, depth_key, ds.name)
        clock.stage("fragments")
        color_b, depth_b, id_b = self.shade.run(q, variant, ds, tris, verts, uniforms, lights,
                                                depth_key, vis_tri, frags, width, height)
        clock.stage("shade")
        if plan.out_width != width or plan.out_height != height:
            color_b, depth_b, id_b = self.resolve.run(q, variant, color_b, depth_b, id_b,
                                                      plan.out_width, plan.out_height)
            clock.stage("resolve")
        return StageBuffers(plan, ds, uniforms, lights, verts, tris, n_setup, bins, depth_key,
                            vis_tri, color_b, depth_b, id_b, tiles_x, tiles_y, frags,
                            clock, lists)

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
    n_setup: TriSetup records (setup); bins: :class:`Bins` (bin); lists: :class:`TileLists`
    (coarse: what raster and fragments walk); depth_key, vis_tri: float32
    key and int32 setup index per rendered pixel (raster); color, depth, tri_id: RGBA8, view
    depth and source triangle per output pixel (shade, then resolve when supersampled);
    tiles_x, tiles_y: the tile grid of the rendered (supersampled) size; fragments: the
    transparent fragments per rendered pixel (:class:`Fragments`; sorted by shade); clock:
    the :class:`StageClock` of the frame."""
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
    clock: Optional[StageClock] = None     # per-stage marker events (the profile option)
    lists: Optional[TileLists] = None      # what raster and fragments walked (coarse)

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
