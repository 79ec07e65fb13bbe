"""Mesa llvmpipe peer: the same GLB, camera path and Lambert + ambient shading as
bench/benches/peers.rs, 640x480, depth test, back-face culling, one readback per frame.

Run with EGL_PLATFORM=surfaceless LP_NUM_THREADS=1 (bench/run.sh sets them).
Needs Debian libegl-mesa0 libgl1-mesa-dri and `pip install moderngl numpy`."""
import json, math, os, struct, sys, time
import numpy as np
import moderngl

W, H = 640, 480
LIGHT = np.array([-0.4, 0.5, 0.77], dtype=np.float32)
LIGHT /= np.linalg.norm(LIGHT)
AMBIENT = 0.2


def load_glb(path):
    b = open(path, "rb").read()
    jl = struct.unpack("<I", b[12:16])[0]
    j = json.loads(b[20:20 + jl])
    bin0 = 20 + jl + 8

    def acc(k):
        a = j["accessors"][k]
        bv = j["bufferViews"][a["bufferView"]]
        o = bin0 + bv.get("byteOffset", 0) + a.get("byteOffset", 0)
        dt = {5126: np.float32, 5125: np.uint32, 5123: np.uint16}[a["componentType"]]
        n = {"VEC3": 3, "SCALAR": 1}[a["type"]]
        arr = np.frombuffer(b[o:o + a["count"] * n * np.dtype(dt).itemsize], dtype=dt)
        return arr.reshape(-1, n) if n > 1 else arr
    prim = j["meshes"][0]["primitives"][0]
    at = prim["attributes"]
    pos, nrm = acc(at["POSITION"]), acc(at["NORMAL"])
    col = acc(at["COLOR_0"]) if "COLOR_0" in at else np.full_like(pos, 0.7)
    idx = acc(prim["indices"]).astype(np.uint32)
    return pos, nrm, col, idx


def look_at(eye, c, up):
    f = c - eye; f /= np.linalg.norm(f)
    s = np.cross(f, up); s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.identity(4, dtype=np.float32)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective(fovy, aspect, n, f):
    t = 1.0 / math.tan(fovy / 2)
    m = np.zeros((4, 4), dtype=np.float32)
    m[0, 0], m[1, 1] = t / aspect, t
    m[2, 2], m[2, 3] = (f + n) / (n - f), 2 * f * n / (n - f)
    m[3, 2] = -1
    return m


def framing(pos):
    """Bounding-box centre and radius, computed once (as Framing::new in bench/src/lib.rs)."""
    lo, hi = pos.min(0), pos.max(0)
    return (lo + hi) / 2, np.linalg.norm(hi - lo) / 2


def camera(c, r, i, n):
    yaw = 0.5 * math.sin(i / max(n, 1) * 2 * math.pi)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rot = np.identity(4, dtype=np.float32)
    rot[0, 0], rot[0, 2], rot[2, 0], rot[2, 2] = cy, sy, -sy, cy
    t1 = np.identity(4, dtype=np.float32); t1[:3, 3] = c
    t2 = np.identity(4, dtype=np.float32); t2[:3, 3] = -c
    model = t1 @ rot @ t2
    view = look_at(c + np.array([0, 0, 2.6 * r], dtype=np.float32), c, np.array([0, 1, 0], dtype=np.float32))
    proj = perspective(0.8, W / H, 0.1 * r, 10 * r)
    return model, view, proj


def main():
    path = sys.argv[1]
    frames = int(sys.argv[2]) if len(sys.argv) > 2 else 300
    pos, nrm, col, idx = load_glb(path)
    ctx = moderngl.create_standalone_context(backend="egl")
    prog = ctx.program(vertex_shader="""#version 330
        uniform mat4 mvp; uniform mat4 model;
        in vec3 in_pos; in vec3 in_nrm; in vec3 in_col;
        out vec3 v_n; out vec3 v_c;
        void main(){ gl_Position = mvp * vec4(in_pos,1.0); v_n = mat3(model)*in_nrm; v_c = in_col; }""",
        fragment_shader="""#version 330
        uniform vec3 light; uniform float ambient;
        in vec3 v_n; in vec3 v_c; out vec4 f;
        void main(){ f = vec4(v_c * (ambient + max(dot(normalize(v_n), light), 0.0)), 1.0); }""")
    vbo = ctx.buffer(np.hstack([pos, nrm, col]).astype("f4").tobytes())
    ibo = ctx.buffer(idx.tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f 3f 3f", "in_pos", "in_nrm", "in_col")], ibo)
    fbo = ctx.simple_framebuffer((W, H), components=4)
    fbo.use()
    ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
    prog["light"].value = tuple(LIGHT)
    prog["ambient"].value = AMBIENT

    c, r = framing(pos)

    def run(n):
        covered = 0
        t = time.perf_counter()
        for i in range(n):
            model, view, proj = camera(c, r, i, n)
            prog["mvp"].write((proj @ view @ model).T.astype("f4").tobytes())
            prog["model"].write(model.T.astype("f4").tobytes())
            fbo.clear(0, 0, 0, 1, depth=1.0)
            vao.render(moderngl.TRIANGLES)
            px = fbo.read(components=4)
            covered = int(np.count_nonzero(np.frombuffer(px, dtype=np.uint8).reshape(-1, 4)[:, :3].any(1)))
        return time.perf_counter() - t, covered
    run(3)
    s, cov = run(frames)
    print(json.dumps({"renderer": "mesa-llvmpipe", "threads": os.environ.get("LP_NUM_THREADS"),
                      "renderer_string": ctx.info["GL_RENDERER"], "triangles": len(idx) // 3, "frames": frames,
                      "seconds": round(s, 4), "fps": round(frames / s, 1), "covered_px": cov}))


if __name__ == "__main__":
    main()
