"""clraster against Mesa's llvmpipe (OpenGL on the CPU through moderngl/EGL), side by side.

    pip install '.[pocl,compare]'
    python benchmarks/vs_opengl.py [--size 1920x1080] [--pairs 5] [--scenes sphere,layers]

Both draw the same scene with the same camera and the same lighting equations (Phong,
course text eq. 15-18, VRML 1.0 exponent 128*shininess) with geometry already resident
(llvmpipe: vertex and index buffers uploaded once; clraster: repeated render of one Scene),
both including the read-back of the image into numpy.  Runs alternate A B A B after a
warm-up; the table gives medians and the median of the per-pair ratios, and the agreement of
the two images (PSNR, fraction of pixels more than 8 levels off) so a fast wrong image
cannot win."""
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
uniform int n_dir;
uniform int n_point;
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
    for (int i = 0; i < n_dir; ++i) c += term(n, light_vec[i].xyz, e, light_color[i]);
    for (int i = n_dir; i < n_dir + n_point; ++i) {
        vec3 d = light_vec[i].xyz - v_pos;
        c += term(n, normalize(d), e, light_color[i]);
    }
    f_color = vec4(clamp(c, 0.0, 1.0), 1.0);
}
"""


class GLRenderer:
    def __init__(self, width, height):
        import moderngl
        self.ctx = moderngl.create_standalone_context(backend="egl")
        self.renderer_name = self.ctx.info["GL_RENDERER"]
        self.prog = self.ctx.program(vertex_shader=VERTEX_SHADER,
                                     fragment_shader=FRAGMENT_SHADER)
        self.fbo = self.ctx.simple_framebuffer((width, height), components=4)
        self.width, self.height = width, height

    def upload(self, scene):
        pos = (scene.positions - scene.origin).astype("f4")
        nrm = scene.normals.astype("f4")
        vbo = self.ctx.buffer(np.hstack([pos, nrm]).astype("f4").tobytes())
        ibo = self.ctx.buffer(scene.triangles.astype("i4").tobytes())
        self.vao = self.ctx.vertex_array(self.prog, [(vbo, "3f 3f", "in_pos", "in_normal")],
                                         index_buffer=ibo)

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
        self.prog["clip_from_local"].write((p @ view).T.astype("f4").tobytes())
        self.prog["view_from_local"].write(view.T.astype("f4").tobytes())
        m = scene.materials[0]
        self.prog["ambient_term"].value = tuple(np.asarray(m.emissive) + u["depth"][3] *
                                                np.asarray(m.ambient))
        self.prog["kd"].value = tuple(m.diffuse)
        self.prog["ks"].value = tuple(m.specular)
        self.prog["exponent"].value = m.exponent
        self.prog["n_dir"].value = params.n_dir
        self.prog["n_point"].value = params.n_point
        lv = np.zeros((8, 4), "f4")
        lc = np.zeros((8, 3), "f4")
        k = len(params.lights)
        lv[:k] = params.lights["vector"]
        lc[:k] = params.lights["color"][:, :3]
        self.prog["light_vec"].write(lv.tobytes())
        self.prog["light_color"].write(lc.tobytes())

    def render(self):
        import moderngl
        self.fbo.use()
        self.ctx.enable(moderngl.DEPTH_TEST)
        self.ctx.clear(0, 0, 0, 1, depth=1.0)
        self.vao.render()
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


def measure(names, width, height, pairs, device=None):
    cr = clraster.Renderer(device)
    gl = GLRenderer(width, height)
    rows = []
    for name in names:
        label, make = SCENES[name]
        scene = make()
        params = cr.plan(scene, width, height, shading="phong").params
        gl.upload(scene)
        gl.set_frame(scene, params)
        for _ in range(2):                        # warm-up: builds, uploads, JIT
            frame = cr.render(scene, width, height, shading="phong")
            gl_img = gl.render()
        t_cl, t_gl = [], []
        for _ in range(pairs):
            t0 = time.perf_counter()
            frame = cr.render(scene, width, height, shading="phong")
            t1 = time.perf_counter()
            gl_img = gl.render()
            t2 = time.perf_counter()
            t_cl.append(t1 - t0)
            t_gl.append(t2 - t1)
        ratio = statistics.median(a / b for a, b in zip(t_cl, t_gl))
        err = np.abs(frame.color.astype(int) - gl_img.astype(int)).max(axis=2)
        rows.append({"scene": name, "label": label, "triangles": scene.n_triangles,
                     "clraster_ms": 1e3 * statistics.median(t_cl),
                     "llvmpipe_ms": 1e3 * statistics.median(t_gl), "ratio": ratio,
                     "psnr": psnr(frame.color, gl_img), "off8": float((err > 8).mean())})
    return rows, cr.device.name, gl.renderer_name


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", default="1920x1080")
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--scenes", default="sphere,spheres,layers")
    ap.add_argument("--device", default=None)
    args = ap.parse_args(argv)
    w, h = (int(v) for v in args.size.split("x"))
    rows, dev, gl_name = measure(args.scenes.split(","), w, h, args.pairs, args.device)
    print(f"# {time.strftime('%Y-%m-%d')}  {w}x{h}  Phong  clraster on {dev}  vs  {gl_name}")
    print("| scene | triangles | clraster ms | llvmpipe ms | ratio (median of pairs) | "
          "PSNR dB | pixels > 8 off |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['label']} | {r['triangles']} | {r['clraster_ms']:.1f} | "
              f"{r['llvmpipe_ms']:.1f} | {r['ratio']:.2f} | {r['psnr']:.1f} | "
              f"{100 * r['off8']:.3f} % |")


if __name__ == "__main__":
    main()
