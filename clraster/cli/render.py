"""``clraster render SCENE -o OUT``: one image (and optionally its depth and id maps)."""
from .loading import add_load_options, load_kwargs
from .options import add_camera_options, add_render_options, camera_spec, render_options, warn


def add_parser(sub):
    r = sub.add_parser("render", help="render a VRML 1.0 file to an image")
    r.add_argument("scene")
    r.add_argument("-o", "--output", required=True,
                   help="image file: .ppm or .png (.jpg, .bmp, .tif, .webp with Pillow)")
    r.add_argument("--ascii", action="store_true", help="write P3 instead of P6 (.ppm)")
    r.add_argument("--depth-out", default=None, metavar="FILE",
                   help="depth map: .pgm (16-bit, normalised) or .npy (float32 distances)")
    r.add_argument("--id-out", default=None, metavar="FILE",
                   help="triangle ids: .npy (int32, -1 where nothing was drawn)")
    add_render_options(r)
    add_camera_options(r)
    add_load_options(r)
    r.set_defaults(run=run)


def run(args):
    from ..images.output import check_names, frame_files, write_files
    from ..renderer import Renderer
    from ..scene.vrml import load
    check_names(args.output, args.depth_out, args.id_out, args.ascii)
    spec = camera_spec(args)
    scene = load(args.scene, **load_kwargs(args))
    warn(scene.warnings)
    w, h = args.size
    frame = Renderer(args.device).render(scene, width=w, height=h,
                                         camera=spec.resolve(scene, w / h),
                                         **render_options(args))
    write_files(frame_files(frame, args.output, args.depth_out, args.id_out, args.ascii))
    if args.profile:
        print(profile_table(frame.stats["ms"]))
    return 0


def median_profile(profiles):
    """{stage: median ms} over several frames' ``stats["ms"]`` (the first frame's stages)."""
    import statistics
    return {name: statistics.median(p.get(name, 0.0) for p in profiles)
            for name in profiles[0]}


def profile_table(ms):
    """The per-stage times of ``frame.stats["ms"]`` as a text table, one stage a line."""
    width = max(len(name) for name in ms)
    lines = [f"{'stage':<{width}}  {'ms':>9}"]
    lines += [f"{name:<{width}}  {value:9.2f}" for name, value in ms.items()]
    return "\n".join(lines)
