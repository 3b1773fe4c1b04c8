"""``clraster turntable SCENE -o 'frames/frame_%04d.png' --frames N``: an orbit of frames."""
import math
import sys

from .loading import add_load_options, load_kwargs
from .render import median_profile, profile_table
from .options import (add_camera_options, add_quiet, add_render_options, camera_spec,
                      render_options, warn)


def add_parser(sub):
    t = sub.add_parser("turntable", help="frames from a camera circling the scene's centre")
    t.add_argument("scene")
    t.add_argument("-o", "--output", required=True, metavar="PATTERN",
                   help="frame files with one printf field, e.g. 'frames/frame_%%04d.png'")
    t.add_argument("--frames", type=int, default=120,
                   help="frames in the orbit, 1 to 36000 (default 120)")
    t.add_argument("--elevation", type=float, default=None, metavar="DEG",
                   help="camera angle above the horizontal plane (default: the world "
                        "camera's)")
    t.add_argument("--degrees", type=float, default=360.0,
                   help="how far the orbit turns (default 360)")
    t.add_argument("--depth-out", default=None, metavar="PATTERN",
                   help="depth maps too, e.g. 'frames/depth_%%04d.pgm'")
    t.add_argument("--ascii", action="store_true", help="write P3 instead of P6 (.ppm)")
    add_render_options(t)
    add_camera_options(t, position=False)
    add_load_options(t)
    add_quiet(t)
    t.set_defaults(run=run)


def run(args):
    from ..errors import RenderOptionError
    from ..images.output import check_names
    from ..progress import Progress
    from ..renderer import Renderer
    from ..scene.vrml import load
    from ..frames.turntable import frame_path, render_turntable
    if args.frames < 1:
        raise RenderOptionError(f"--frames {args.frames}: need at least 1")
    for flag, value in (("--elevation", args.elevation), ("--degrees", args.degrees)):
        if value is not None and not math.isfinite(value):
            raise RenderOptionError(f"{flag} {value}: give a finite number of degrees")
    check_names(frame_path(args.output, 0),
                frame_path(args.depth_out, 0) if args.depth_out else None, None, args.ascii)
    scene = load(args.scene, **load_kwargs(args))
    warn(scene.warnings)
    base = camera_spec(args).base_camera(scene)
    w, h = args.size
    progress = Progress(args.frames, "frames", "fps", quiet=args.quiet)
    try:
        summary = render_turntable(Renderer(args.device), scene, args.output, args.frames, w, h,
                                   args.elevation, args.degrees, base, args.up,
                                   render_options(args), args.depth_out, args.ascii, progress)
    finally:
        progress.close()
    if not args.quiet:
        sys.stderr.write(
            f"turntable: {summary['frames']} frames of {w}x{h} in {summary['seconds']:.2f} s "
            f"({summary['fps']:.1f} fps); scene uploads {summary['uploads']}, kernel builds "
            f"{summary['builds']}, of which after the first frame: "
            f"{summary['uploads_after_first']} uploads, {summary['builds_after_first']} "
            "builds\n")
    if summary["ms"]:
        print(f"median of {len(summary['ms'])} frames")
        print(profile_table(median_profile(summary["ms"])))
    return 0
