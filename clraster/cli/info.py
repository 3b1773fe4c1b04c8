"""``clraster info SCENE``: what the file holds and what the loader warned about."""
from .loading import add_load_options, load_kwargs


def add_parser(sub):
    p = sub.add_parser("info", help="triangles, bounds, cameras, lights, materials, "
                                    "textures and loader warnings of a scene")
    p.add_argument("scene")
    p.add_argument("--json", action="store_true",
                   help="print strict JSON instead of text (a number that is not finite, "
                        "such as a NaN in the file, is null)")
    add_load_options(p)
    p.set_defaults(run=run)


def run(args):
    from ..info import format_info, info_json, scene_info
    from ..scene.vrml import load
    info = scene_info(load(args.scene, **load_kwargs(args)))
    print(info_json(info) if args.json else format_info(info))
    return 0
