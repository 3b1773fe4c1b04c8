"""``clraster info SCENE``: what the file holds and what the loader warned about."""
import json


def add_parser(sub):
    p = sub.add_parser("info", help="triangles, bounds, cameras, lights, materials, "
                                    "textures and loader warnings of a scene")
    p.add_argument("scene")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(run=run)


def run(args):
    from ..info import format_info, scene_info
    from ..scene.vrml import load
    info = scene_info(load(args.scene))
    print(json.dumps(info, indent=2) if args.json else format_info(info))
    return 0
