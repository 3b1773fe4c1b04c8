"""``clraster bench``: speed against error for every quality setting, on generated scenes.

Each setting is a compiled kernel variant.  For every (scene, setting) the table gives the
median frame time over several renders after a warm-up, megapixels per second, and the error
against the float64 ray caster (clraster.reference): PSNR, worst pixel error, the fraction of
pixels more than 8 levels off, and the 99th percentile of the depth buffer's relative distance
error over pixels where both show the same triangle (the maximum is set by edge-on
silhouette triangles, where a 1/256 px snap moves depth a lot).
Every setting is compared with the reference of the default model (Phong, mipmapped textures)
sampled as the setting samples (1, 4 or 16 rays per pixel), so a cheaper model (flat shading,
affine interpolation, another depth format) shows its error.  A setting is on a Pareto front
when no other setting is both faster and more accurate: per scene, and over all scenes
(total time against the worst PSNR), which is how a global setting is chosen."""
import csv
import statistics
import sys
import time
from dataclasses import dataclass

import numpy as np

from .errors import RenderOptionError
from .options import RenderOptions, bench_settings
from .reference import render_reference
from .renderer import Renderer
from .scene import meshes
from .scene.cameras import PerspectiveCamera
from .scene.model import DirectionalLight, Material, PointLight, Scene, Texture

#: name -> RenderOptions fields of each setting: every bench field's other choices
#: (RenderOptions metadata "bench"); texture filters are benched on textured scenes only
SETTINGS = {k: v for k, v in bench_settings().items() if "texture_filter" not in v}
TEXTURE_SETTINGS = {k: v for k, v in bench_settings().items() if "texture_filter" in v}
QUICK_SETTINGS = ("default", "flat", "gouraud", "affine", "depth-zw", "depth-int16",
                  "fast-math", "generic-kernel")


def _sphere(quick=False):
    s = meshes.sphere_scene(1500 if quick else 2000, material=Material(diffuse=(0.8, 0.35, 0.2),
                                                        specular=(0.7, 0.7, 0.7), shininess=0.4))
    s.cameras = [PerspectiveCamera(position=(0.4, 0.5, 2.8)).look_at((0, 0, 0))]
    s.lights = [DirectionalLight(direction=(-0.3, -0.5, -1.0)),
                PointLight(location=(1.5, 1.2, 1.5), color=(0.3, 0.4, 0.8))]
    return s


def _floor(quick=False):
    """A floor to the horizon under a near point light, checker-textured: perspective
    interpolation, texture filtering and depth at a grazing angle."""
    p, n, t = meshes.grid_mesh(8, 8, size=200.0)
    p = p[:, [0, 2, 1]] * (1, 1, -1)
    yy, xx = np.mgrid[0:64, 0:64]
    img = np.zeros((64, 64, 4), np.uint8)
    img[..., 3] = 255
    img[((yy // 8 + xx // 8) % 2) == 0, :3] = (230, 220, 200)
    img[((yy // 8 + xx // 8) % 2) == 1, :3] = (60, 90, 140)
    s = Scene(p, np.tile([0, 1.0, 0], (len(p), 1)), t, uv=(p[:, [0, 2]] / 20.0),
              triangle_texture=np.zeros(len(t), np.int32), textures=[Texture(img)],
              materials=[Material(diffuse=(0.9, 0.9, 0.9), specular=(0.4, 0.4, 0.4),
                                  shininess=0.1)])
    s.cameras = [PerspectiveCamera(position=(0, 1.0, 6.0)).look_at((0, 0.4, -20))]
    s.lights = [PointLight(location=(0.5, 0.6, 2.0)), DirectionalLight(direction=(0, -1, -1),
                                                                       intensity=0.4)]
    return s


def _planes(quick=False):
    """Two large planes 1e-3 apart at distance 100, near 1e-3 and far 1e5, the farther
    submitted first: depth precision."""
    def quad(z):
        return [(-60, -60, z), (60, -60, z), (60, 60, z), (-60, 60, z)]
    pos = np.array(quad(-100.001) + quad(-100.0), float)
    s = Scene(pos, np.tile([0, 0, 1.0], (8, 1)), [(0, 1, 2), (0, 2, 3), (4, 5, 6), (4, 6, 7)],
              triangle_material=[0, 0, 1, 1],
              materials=[Material(diffuse=(0.9, 0.1, 0.1)), Material(diffuse=(0.1, 0.2, 0.9))])
    s.cameras = [PerspectiveCamera(position=(0, 0, 0))]
    return s


GLASS_TRANSPARENCY = (0.3, 0.5, 0.7)


def _glass(quick=False, transparency=GLASS_TRANSPARENCY):
    """Three overlapping lit spheres of the given transparencies, both faces drawn (up to
    six layers at a pixel), before an opaque wall: the cost of the fragment lists."""
    n = 500 if quick else 700
    spheres = [meshes.uv_sphere(*meshes.sphere_rings(n), 0.7, c)
               for c in ((-0.45, 0.0, 0.0), (0.45, 0.1, -0.2), (0.0, -0.35, 0.35))]
    wall = meshes.grid_mesh(4, 4, size=8.0, z=-1.5)
    p, nrm, t, which = meshes.merge(wall, *spheres)
    colours = ((0.9, 0.3, 0.2), (0.2, 0.7, 0.3), (0.2, 0.4, 0.9))
    mats = [Material(diffuse=(0.8, 0.8, 0.75))] + [
        Material(diffuse=c, specular=(0.6, 0.6, 0.6), shininess=0.5, transparency=tr)
        for c, tr in zip(colours, transparency)]
    s = Scene(p, nrm, t, triangle_material=which, materials=mats)
    s.cameras = [PerspectiveCamera(position=(0.3, 0.4, 3.2)).look_at((0, 0, 0))]
    s.lights = [DirectionalLight(direction=(-0.3, -0.5, -1.0)),
                PointLight(location=(1.5, 1.2, 1.5), color=(0.5, 0.5, 0.6))]
    return s


def _glass_opaque(quick=False):
    """The glass scene with every material opaque: the baseline of its cost."""
    return _glass(quick, (0.0,) * len(GLASS_TRANSPARENCY))


#: name -> (make scene, extra render options, uses textures)
SCENES = {"sphere": (_sphere, {}, False),
          "floor": (_floor, {}, True),
          "planes": (_planes, {"near": 1e-3, "far": 1e5}, False),
          "glass": (_glass, {}, False),
          "glass-opaque": (_glass_opaque, {}, False)}
#: (transparent scene, the same scene opaque): the cost of transparency, setting by setting
TRANSPARENCY_PAIRS = (("glass", "glass-opaque"),)


@dataclass
class Row:
    scene: str
    setting: str
    ms: float
    mpix_s: float
    psnr: float
    max_err: int
    bad_frac: float
    depth_err: float
    pareto: bool = False


def _psnr(a, b):
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if mse == 0 else float(10 * np.log10(255.0 ** 2 / mse))


def _time(renderer, scene, w, h, kw, runs):
    renderer.render(scene, w, h, **kw)                 # warm-up: build, upload, first touch
    times, frame = [], None
    for _ in range(runs):
        t0 = time.perf_counter()
        frame = renderer.render(scene, w, h, **kw)
        frame.color                     # the colour read-back is part of a frame's time
        times.append(time.perf_counter() - t0)
    return statistics.median(times), frame


def mark_pareto(rows):
    for r in rows:
        r.pareto = not any(o is not r and o.ms <= r.ms and o.psnr >= r.psnr
                           and (o.ms < r.ms or o.psnr > r.psnr) for o in rows)


def summary(rows):
    """One row per setting run on every scene: total ms, worst PSNR, worst pixel, largest
    bad fraction and depth error; Pareto-marked over settings."""
    scenes = list(dict.fromkeys(r.scene for r in rows))
    out = []
    for setting in dict.fromkeys(r.setting for r in rows):
        sub = [r for r in rows if r.setting == setting]
        if len(sub) != len(scenes):
            continue
        out.append(Row("all", setting, sum(r.ms for r in sub),
                       sum(r.mpix_s for r in sub) / len(sub), min(r.psnr for r in sub),
                       max(r.max_err for r in sub), max(r.bad_frac for r in sub),
                       max(r.depth_err for r in sub)))
    mark_pareto(out)
    return out


def run(size=(320, 240), quick=False, device=None, scenes=None, progress=None):
    """Rows of the bench, one per (scene, setting)."""
    w, h = size
    renderer = Renderer(device)
    runs = 3 if quick else 7
    rows = []
    for name in scenes or SCENES:
        make, extra, textured = SCENES[name]
        scene = make(quick)
        settings = dict(SETTINGS, **(TEXTURE_SETTINGS if textured else {}))
        if quick:
            settings = {k: v for k, v in settings.items() if k in QUICK_SETTINGS}
        refs = {}
        scene_rows = []
        for setting, kw in settings.items():
            kw = dict(extra, **kw)
            # the exact model's reference with the setting's view and sampling (1, 4 or 16
            # rays a pixel): the approximations (model and quality fields) show their error
            ref_opts = RenderOptions(**kw).of_roles("view", "sampling")
            key = tuple(sorted(ref_opts.items()))
            if key not in refs:
                refs[key] = render_reference(scene, w, h, **ref_opts)
            ref = refs[key]
            ms, frame = _time(renderer, scene, w, h, kw, runs)
            err = np.abs(frame.color.astype(int) - ref.color.astype(int)).max(axis=2)
            same = (frame.triangle_id == ref.triangle_id) & (ref.triangle_id >= 0)
            depth_err = (float(np.percentile(np.abs(frame.depth[same] - ref.depth[same])
                                             / ref.depth[same], 99)) if same.any() else 0.0)
            scene_rows.append(Row(name, setting, 1e3 * ms, w * h / ms / 1e6,
                                  _psnr(frame.color, ref.color), int(err.max()),
                                  float((err > 8).mean()), depth_err))
            if progress:
                progress(scene_rows[-1])
        mark_pareto(scene_rows)
        rows += scene_rows
    return rows, renderer.device.name


COLUMNS = ("scene", "setting", "ms", "mpix_s", "psnr", "max_err", "bad_frac", "depth_err",
           "pareto")


def _fmt(r):
    return (r.scene, r.setting, f"{r.ms:.2f}", f"{r.mpix_s:.1f}",
            "inf" if r.psnr == float("inf") else f"{r.psnr:.1f}", str(r.max_err),
            f"{r.bad_frac:.4f}", f"{r.depth_err:.2e}", "*" if r.pareto else "")


def _table(rows):
    out = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * 2 + "---:|" * (len(COLUMNS) - 2)]
    return out + ["| " + " | ".join(_fmt(r)) + " |" for r in rows]


def transparency_cost(rows):
    """(transparent scene, setting, its ms, the opaque scene's ms, ratio) for every setting
    run on both scenes of a TRANSPARENCY_PAIRS pair."""
    ms = {(r.scene, r.setting): r.ms for r in rows}
    out = []
    for clear, opaque in TRANSPARENCY_PAIRS:
        for r in rows:
            if r.scene == clear and (opaque, r.setting) in ms:
                base = ms[(opaque, r.setting)]
                out.append((clear, r.setting, r.ms, base, r.ms / base if base > 0 else
                            float("inf")))
    return out


def markdown(rows, header):
    """A table per scene, the cost of transparency, then the summary over all scenes."""
    out = [header, ""]
    for name in dict.fromkeys(r.scene for r in rows):
        out += [f"### {name}", ""] + _table([r for r in rows if r.scene == name]) + [""]
    cost = transparency_cost(rows)
    if cost:
        out += ["### transparency: ms against the same scene opaque", "",
                "| scene | setting | ms | opaque ms | ratio |", "|---|---|---:|---:|---:|"]
        out += [f"| {c} | {st} | {a:.2f} | {b:.2f} | {q:.2f} |" for c, st, a, b, q in cost]
        out.append("")
    out += ["### all scenes: total ms, worst PSNR / pixel / fractions", ""]
    out += _table(summary(rows))
    return "\n".join(out) + "\n"


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(COLUMNS)
        for r in rows:
            wr.writerow([r.scene, r.setting, f"{r.ms:.4f}", f"{r.mpix_s:.3f}", f"{r.psnr:.3f}",
                         r.max_err, f"{r.bad_frac:.6f}", f"{r.depth_err:.6e}", int(r.pareto)])


def _have_matplotlib():
    """Whether matplotlib can be imported (found without importing it)."""
    import importlib.util
    return importlib.util.find_spec("matplotlib") is not None


def plot(path, rows):
    """Time against error per scene (needs matplotlib); returns False when it is missing."""
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    names = list(dict.fromkeys(r.scene for r in rows))
    fig, axes = plt.subplots(1, len(names), figsize=(5 * len(names), 4), squeeze=False)
    for ax, name in zip(axes[0], names):
        sub = [r for r in rows if r.scene == name]
        for r in sub:
            y = min(r.psnr, 100.0)
            ax.scatter(r.ms, y, c="C3" if r.pareto else "C0")
            ax.annotate(r.setting, (r.ms, y), fontsize=7)
        ax.set_title(name)
        ax.set_xlabel("ms per frame")
        ax.set_ylabel("PSNR dB (capped at 100)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    return True


def main(args):
    size = tuple(args.size) if args.size else ((160, 120) if args.quick else (256, 192))
    quiet = getattr(args, "quiet", False) or not sys.stderr.isatty()

    def progress(r):
        if not quiet:
            sys.stderr.write(f"  {r.scene:8s} {r.setting:14s} {r.ms:8.2f} ms\n")
    if args.plot and not _have_matplotlib():        # before the bench, not after it
        raise RenderOptionError("--plot needs matplotlib (pip install matplotlib)")
    t0 = time.perf_counter()
    rows, device = run(size, args.quick, args.device, progress=progress)
    header = (f"clraster bench, {time.strftime('%Y-%m-%d')}, {size[0]}x{size[1]}, device "
              f"{device}; * = on the speed-error Pareto front of its scene")
    text = markdown(rows, header)
    print(text)
    print(f"({time.perf_counter() - t0:.0f} s)")
    if args.csv:
        write_csv(args.csv, rows)
    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write(text)
    if args.plot and not plot(args.plot, rows):
        sys.stderr.write("clraster: --plot needs matplotlib (pip install matplotlib); "
                         "no plot written\n")
    return 0
