"""clraster against Mesa's llvmpipe (OpenGL on the CPU through moderngl/EGL), side by side.

    pip install '.[pocl,compare]'
    python benchmarks/vs_opengl.py [--size 1920x1080] [--pairs 5] [--scenes sphere,layers]
                                   [--profile]

Both draw the same scene with the same camera and the same lighting equations (Phong,
course text eq. 15-18, VRML 1.0 exponent 128*shininess) with geometry already resident
(llvmpipe: vertex and index buffers uploaded once; clraster: repeated render of one Scene),
both including the read-back of the colour image into numpy (clraster reads depth and
triangle ids only when asked, so neither reads them here).

The llvmpipe side is set up as a GL user would for the same work: back faces of solid shapes
culled (GL_CULL_FACE on the triangles clraster may cull, off for the rest), and a fragment
shader specialised to the scene's light counts (compile-time loop bounds), as clraster's
kernels are.  The former configuration (every face drawn, light counts as uniforms) runs
in the same rounds and keeps its column for comparison.  Rounds alternate clraster, GL,
former GL after a warm-up; the table gives medians and the median of the per-round ratios,
and the agreement of the two images (PSNR, fraction of pixels more than 8 levels off) so a
fast wrong image cannot win.  --profile adds clraster's per-stage times (median of 3
profiled renders, OpenCL profiling events)."""
import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
import clraster  # noqa: E402
from clraster.scene import meshes  # noqa: E402

VERTEX_SHADER = """
#version 330
uniform mat4 clip_from_local;
uniform mat4 view_from_local;
in vec3 in_pos;
in vec3 in_normal;
out vec3 v_pos;
out vec3 v_normal;
void main() {
    vec4 p = vec4(in_pos, 1.0);
    gl_Position = clip_from_local * p;
    v_pos = (view_from_local * p).xyz;
    v_normal = mat3(view_from_local) * in_normal;
}
"""

FRAGMENT_SHADER = """
#version 330
uniform vec3 ambient_term;     // emissive + I_a * k_a
uniform vec3 kd;
uniform vec3 ks;
uniform float exponent;
LIGHT_COUNTS
uniform vec4 light_vec[8];
uniform vec3 light_color[8];
in vec3 v_pos;
in vec3 v_normal;
out vec4 f_color;
vec3 term(vec3 n, vec3 l, vec3 e, vec3 I) {
    float ndl = dot(n, l);
    if (ndl <= 0.0) return vec3(0.0);
    vec3 s = normalize(e + l);
    float nds = dot(n, s);
    float sp = nds > 0.0 ? (exponent > 0.0 ? exp2(exponent * log2(nds)) : 1.0) : 0.0;
    return I * (ndl * kd + sp * ks);
}
void main() {
    vec3 n = normalize(v_normal);
    if (!gl_FrontFacing) n = -n;
    vec3 e = normalize(-v_pos);
    vec3 c = ambient_term;
    for (int i = 0; i < N_DIR; ++i) c += term(n, light_vec[i].xyz, e, light_color[i]);
    for (int i = N_DIR; i < N_DIR + N_POINT; ++i) {
        vec3 d = light_vec[i].xyz - v_pos;
        c += term(n, normalize(d), e, light_color[i]);
    }
    f_color = vec4(clamp(c, 0.0, 1.0), 1.0);
}
"""


def fragment_shader(n_dir=None, n_point=None):
    """The Phong fragment shader: with light counts, specialised to them (constant loop
    bounds the compiler unrolls); without, the counts are uniforms (the former setup)."""
    if n_dir is None:
        counts = "uniform int n_dir;\nuniform int n_point;\n#define N_DIR n_dir\n" \
                 "#define N_POINT n_point"
    else:
        counts = f"#define N_DIR {int(n_dir)}\n#define N_POINT {int(n_point)}"
    return FRAGMENT_SHADER.replace("LIGHT_COUNTS", counts)


class GLRenderer:
    """llvmpipe through moderngl: ``render(fair=True)`` culls the back faces of the
    triangles clraster may cull and runs the shader specialised to the scene's lights;
    ``render(fair=False)`` is the former setup (every face, light counts as uniforms)."""

    def __init__(self, width, height):
        try:
            import moderngl
        except ImportError:
            sys.exit("vs_opengl: moderngl is not installed: pip install '.[compare]'")
        self.ctx = moderngl.create_standalone_context(backend="egl")
        self.renderer_name = self.ctx.info["GL_RENDERER"]
        self.fbo = self.ctx.simple_framebuffer((width, height), components=4)
        self.width, self.height = width, height

    def upload(self, scene, params):
        """Programs for the scene's light counts, its buffers resident, its draws: the
        cullable triangles (back faces culled) and the rest (two-sided)."""
        ctx = self.ctx
        self.fair_prog = ctx.program(vertex_shader=VERTEX_SHADER,
                                     fragment_shader=fragment_shader(params.n_dir,
                                                                     params.n_point))
        self.old_prog = ctx.program(vertex_shader=VERTEX_SHADER,
                                    fragment_shader=fragment_shader())
        pos = (scene.positions - scene.origin).astype("f4")
        nrm = scene.normals.astype("f4")
        vbo = ctx.buffer(np.hstack([pos, nrm]).astype("f4").tobytes())
        tris = scene.triangles.astype("i4")
        attrs = ("3f 3f", "in_pos", "in_normal")
        self.old_vao = ctx.vertex_array(self.old_prog, [(vbo, *attrs)],
                                        index_buffer=ctx.buffer(tris.tobytes()))
        cull = np.asarray(scene.triangle_cull, bool)
        self.fair_draws = [(ctx.vertex_array(self.fair_prog, [(vbo, *attrs)],
                                             index_buffer=ctx.buffer(part.tobytes())), culled)
                           for part, culled in ((tris[cull], True), (tris[~cull], False))
                           if len(part)]

    def set_frame(self, scene, params):
        """Same camera and lights as clraster: GL depth from a standard projection."""
        u = params.uniforms[0]
        view = u["view_from_local"].astype(np.float64)
        n, f = params.near, params.far
        p = np.zeros((4, 4))
        clip = u["clip_from_local"].astype(np.float64)
        proj = clip @ np.linalg.inv(view)
        p[0, 0], p[1, 1] = proj[0, 0], proj[1, 1]
        p[2, 2], p[2, 3], p[3, 2] = -(f + n) / (f - n), -2 * f * n / (f - n), -1
        m = scene.materials[0]
        lv = np.zeros((8, 4), "f4")
        lc = np.zeros((8, 3), "f4")
        k = len(params.lights)
        lv[:k] = params.lights["vector"]
        lc[:k] = params.lights["color"][:, :3]
        for prog in (self.fair_prog, self.old_prog):
            prog["clip_from_local"].write((p @ view).T.astype("f4").tobytes())
            prog["view_from_local"].write(view.T.astype("f4").tobytes())
            prog["ambient_term"].value = tuple(np.asarray(m.emissive) + u["depth"][3] *
                                               np.asarray(m.ambient))
            prog["kd"].value = tuple(m.diffuse)
            prog["ks"].value = tuple(m.specular)
            prog["exponent"].value = m.exponent
            for key, table in (("light_vec", lv), ("light_color", lc)):
                if key in prog:          # a specialised shader keeps the lights it reads
                    prog[key].write(table[:prog[key].array_length].tobytes())
        self.old_prog["n_dir"].value = params.n_dir
        self.old_prog["n_point"].value = params.n_point

    def render(self, fair=True):
        import moderngl
        self.fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.clear(0, 0, 0, 1, depth=1.0)
        if fair:
            for vao, culled in self.fair_draws:
                (self.ctx.enable if culled else self.ctx.disable)(moderngl.CULL_FACE)
                vao.render()
        else:
            self.ctx.disable(moderngl.CULL_FACE)
            self.old_vao.render()
        data = self.fbo.read(components=3)
        img = np.frombuffer(data, np.uint8).reshape(self.height, self.width, 3)
        return img[::-1]


def scene_sphere(n_tris):
    s = meshes.sphere_scene(n_tris)
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 2.6))]
    s.lights = [clraster.DirectionalLight(direction=(-0.4, -0.5, -1.0))]
    return s


def scene_spheres(n_spheres=1000, tris_each=360):
    """``n_spheres`` small spheres in one mesh, a directional and a point light."""
    n_lon = 15
    n_lat = tris_each // (2 * n_lon) + 1
    p0, n0, t0 = meshes.uv_sphere(n_lat, n_lon, radius=0.045)
    rng = np.random.default_rng(1)
    side = int(np.ceil(n_spheres ** (1 / 3)))
    centers = np.stack(np.meshgrid(*[np.linspace(-1, 1, side)] * 3), -1).reshape(-1, 3)
    centers = centers[:n_spheres] + rng.uniform(-0.03, 0.03, (n_spheres, 3))
    pos = (p0[None] + centers[:, None]).reshape(-1, 3)
    nrm = np.tile(n0, (n_spheres, 1))
    tri = (t0[None] + (np.arange(n_spheres) * len(p0))[:, None, None]).reshape(-1, 3)
    mat = clraster.Material(diffuse=(0.3, 0.6, 0.8), specular=(0.6, 0.6, 0.6), shininess=0.3)
    s = clraster.Scene(pos, nrm, tri, materials=[mat], triangle_cull=np.ones(len(tri), bool))
    s.cameras = [clraster.PerspectiveCamera(position=(0.3, 0.4, 3.4)).look_at((0, 0, 0))]
    s.lights = [clraster.DirectionalLight(direction=(-0.4, -0.5, -1.0)),
                clraster.PointLight(location=(1.2, 1.5, 1.8), color=(0.6, 0.5, 0.4))]
    return s


def scene_layers(n_layers):
    p, n, t = meshes.quad_layers(n_layers)
    mat = clraster.Material(diffuse=(0.7, 0.6, 0.5), specular=(0.5, 0.5, 0.5), shininess=0.2)
    s = clraster.Scene(p, n, t, materials=[mat])
    s.cameras = [clraster.PerspectiveCamera(position=(0.0, 0.0, 0.0))]
    s.lights = [clraster.PointLight(location=(0.3, 0.2, 0.5))]
    return s


SCENES = {"sphere": ("1M-triangle sphere, 1 directional light",
                     lambda: scene_sphere(1_000_000)),
          "spheres": ("1000 small spheres (360k triangles), directional + point light",
                      lambda: scene_spheres(1000, 360)),
          "layers": ("64 screen-filling layers back to front, point light",
                     lambda: scene_layers(64))}


def psnr(a, b):
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def measure(names, width, height, pairs, device=None, profile=False):
    cr = clraster.Renderer(device)
    gl = GLRenderer(width, height)
    rows = []
    for name in names:
        label, make = SCENES[name]
        scene = make()
        params = cr.plan(scene, width, height, shading="phong").params
        gl.upload(scene, params)
        gl.set_frame(scene, params)

        def draw_clraster():
            return cr.render(scene, width, height, shading="phong").color
        for _ in range(2):                        # warm-up: builds, uploads, JIT
            cl_img = draw_clraster()
            gl_img = gl.render(fair=True)
            gl.render(fair=False)
        t_cl, t_gl, t_old = [], [], []
        for _ in range(pairs):                    # rounds: clraster, GL, former GL
            t0 = time.perf_counter()
            cl_img = draw_clraster()
            t1 = time.perf_counter()
            gl_img = gl.render(fair=True)
            t2 = time.perf_counter()
            gl.render(fair=False)
            t3 = time.perf_counter()
            t_cl.append(t1 - t0)
            t_gl.append(t2 - t1)
            t_old.append(t3 - t2)
        err = np.abs(cl_img.astype(int) - gl_img.astype(int)).max(axis=2)
        row = {"scene": name, "label": label, "triangles": scene.n_triangles,
               "clraster_ms": 1e3 * statistics.median(t_cl),
               "llvmpipe_ms": 1e3 * statistics.median(t_gl),
               "ratio": statistics.median(a / b for a, b in zip(t_cl, t_gl)),
               "old_llvmpipe_ms": 1e3 * statistics.median(t_old),
               "old_ratio": statistics.median(a / b for a, b in zip(t_cl, t_old)),
               "psnr": psnr(cl_img, gl_img), "off8": float((err > 8).mean())}
        if profile:
            runs = [cr.render(scene, width, height, shading="phong", profile=True).stats["ms"]
                    for _ in range(3)]
            row["stages_ms"] = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
        rows.append(row)
    return rows, cr.device.name, gl.renderer_name


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--scenes", default="sphere,spheres,layers")
    ap.add_argument("--device", default=None)
    ap.add_argument("--profile", action="store_true",
                    help="also clraster's per-stage times (median of 3 profiled renders)")
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.split("x"))
    rows, dev, gl_name = measure(args.scenes.split(","), w, h, max(1, args.pairs),
                                 args.device, args.profile)
    print(f"# {time.strftime('%Y-%m-%d')}  {w}x{h}  Phong  clraster on {dev}  vs  {gl_name}, "
          f"median of {args.pairs} rounds")
    print("| scene | triangles | clraster ms | llvmpipe ms (back faces culled, specialised "
          "shader) | ratio | former llvmpipe ms (all faces, generic shader) | former ratio | "
          "PSNR dB | pixels > 8 off |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['label']} | {r['triangles']} | {r['clraster_ms']:.1f} | "
              f"{r['llvmpipe_ms']:.1f} | **{r['ratio']:.2f}** | {r['old_llvmpipe_ms']:.1f} | "
              f"{r['old_ratio']:.2f} | {r['psnr']:.1f} | {100 * r['off8']:.3f} % |")
    if args.profile:
        stages = list(rows[0]["stages_ms"])
        print("\n| scene | " + " | ".join(stages) + " |")
        print("|---|" + "---:|" * len(stages))
        for r in rows:
            print(f"| {r['label']} | " + " | ".join(f"{r['stages_ms'][k]:.1f}" for k in stages)
                  + " |")


if __name__ == "__main__":
    main()
