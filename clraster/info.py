"""``clraster info``: what a loaded scene holds, as a dict, as strict JSON (``--json``) or
as text.

JSON: a number that is not finite (NaN or infinity, which a file can hold) is written as
``null``, so every JSON parser reads the output (``NaN`` and ``Infinity`` are not JSON).
Text: every line is escaped and capped (:func:`clraster.errors.printable`), since names
and warnings come from the file."""
import json
import math

import numpy as np

from .errors import printable

from .scene.cameras import OrthographicCamera
from .scene.model import DirectionalLight, PointLight, SpotLight


def _vec(v):
    return [round(float(x), 6) for x in v]


def _camera(cam):
    out = {"type": type(cam).__name__, "position": _vec(cam.position),
           "orientation": _vec(cam.orientation), "focal_distance": float(cam.focal_distance)}
    if isinstance(cam, OrthographicCamera):
        out["height"] = float(cam.height)
    else:
        out["height_angle_deg"] = round(float(np.degrees(cam.height_angle)), 4)
    return out


def _light(light):
    out = {"type": type(light).__name__, "on": bool(light.on), "color": _vec(light.color),
           "intensity": float(light.intensity)}
    if isinstance(light, (DirectionalLight, SpotLight)):
        out["direction"] = _vec(light.direction)
    if isinstance(light, (PointLight, SpotLight)):
        out["location"] = _vec(light.location)
    if isinstance(light, SpotLight):
        out["cut_off_angle_deg"] = round(float(np.degrees(light.cut_off_angle)), 4)
        out["drop_off_rate"] = float(light.drop_off_rate)
    return out


def scene_info(scene):
    """A JSON-ready summary of ``scene``: counts, bounds, cameras, lights, materials,
    textures and the loader's warnings."""
    bounds = scene.bounds()
    used = np.bincount(scene.triangle_material, minlength=len(scene.materials))
    textured = np.bincount(scene.triangle_texture[scene.triangle_texture >= 0],
                           minlength=len(scene.textures))
    return {
        "name": scene.name,
        "triangles": int(scene.n_triangles),
        "vertices": int(scene.n_vertices),
        "bounds": None if bounds is None else {
            "min": _vec(bounds[0]), "max": _vec(bounds[1]),
            "center": _vec((bounds[0] + bounds[1]) / 2), "size": _vec(bounds[1] - bounds[0])},
        "cameras": [_camera(c) for c in scene.cameras],
        "lights": [_light(li) for li in scene.lights],
        "materials": [{"diffuse": _vec(m.diffuse), "ambient": _vec(m.ambient),
                       "specular": _vec(m.specular), "emissive": _vec(m.emissive),
                       "shininess": float(m.shininess), "transparency": float(m.transparency),
                       "triangles": int(n)}
                      for m, n in zip(scene.materials, used)],
        "textures": [{"name": t.name, "width": int(t.image.shape[1]),
                      "height": int(t.image.shape[0]), "components": int(t.components),
                      "wrap": [t.wrap_s, t.wrap_t], "triangles": int(n)}
                     for t, n in zip(scene.textures, textured)],
        "two_sided_triangles": int((~scene.triangle_cull).sum()),
        "lines": int(scene.n_lines),
        "points": int(scene.n_points),
        "lods": _lods(scene),
        "warnings": list(scene.warnings),
    }


def _lods(scene):
    """Each LOD record: world centre, ranges, the branch it lies in and its levels'
    triangle counts (every level is built; a view draws one)."""
    per_branch = np.bincount(scene.triangle_branch[scene.triangle_branch >= 0],
                             minlength=sum(len(lod.branches) for lod in scene.lods))
    return [{"center": _vec(lod.center), "ranges": [float(r) for r in lod.ranges],
             "parent_branch": int(lod.parent),
             "level_triangles": [int(per_branch[b]) for b in lod.branches]}
            for lod in scene.lods]


def info_json(info):
    """``scene_info`` as strict JSON text: non-finite numbers become null."""
    return json.dumps(_finite(info), indent=2, allow_nan=False)


def _finite(value):
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def format_info(info, max_items=12):
    """``scene_info`` as aligned text; long lists show their first ``max_items``."""
    lines = [f"scene      {info['name']}",
             f"triangles  {info['triangles']:,} ({info['two_sided_triangles']:,} two-sided)",
             f"vertices   {info['vertices']:,}"]
    if info["lines"] or info["points"]:
        lines.append(f"lines      {info['lines']:,} segments, {info['points']:,} points")
    b = info["bounds"]
    lines.append("bounds     empty" if b is None else
                 f"bounds     min {_fmt(b['min'])}  max {_fmt(b['max'])}  size {_fmt(b['size'])}")

    def section(title, items, describe):
        lines.append(f"{title:<10} {len(items)}" + ("" if items else " (none)"))
        lines.extend(f"  {describe(x)}" for x in items[:max_items])
        if len(items) > max_items:
            lines.append(f"  ... {len(items) - max_items} more (--json lists all)")

    section("cameras", info["cameras"], lambda c: f"{c['type']} at {_fmt(c['position'])}, "
            + (f"height {c['height']:g}" if "height" in c
               else f"{c['height_angle_deg']:g} deg vertical"))
    section("lights", info["lights"], lambda li: li["type"] + ("" if li["on"] else " (off)")
            + "".join(f", {k} {_fmt(li[k])}" for k in ("direction", "location") if k in li)
            + f", colour {_fmt(li['color'])} x {li['intensity']:g}")
    section("materials", info["materials"], lambda m: f"diffuse {_fmt(m['diffuse'])}, "
            f"specular {_fmt(m['specular'])}, shininess {m['shininess']:g}: "
            f"{m['triangles']:,} triangles")
    section("textures", info["textures"], lambda t: f"{t['name'] or '(inline)'} "
            f"{t['width']}x{t['height']}, {t['components']} components: "
            f"{t['triangles']:,} triangles")
    if info.get("lods"):
        section("LODs", info["lods"], lambda d: f"centre {_fmt(d['center'])}, ranges "
                + ", ".join(f"{r:g}" for r in d["ranges"]) + ": levels of "
                + ", ".join(f"{n:,}" for n in d["level_triangles"]) + " triangles")
    section("warnings", info["warnings"], str)
    return "\n".join(printable(line) for line in lines)


def _fmt(v):
    return "(" + ", ".join(f"{x:.4g}" for x in v) + ")"
