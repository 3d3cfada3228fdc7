"""A reference host: draws a texgraph bundle with moderngl on a headless EGL context, reading only
the bundle (its glsl330.json manifest, the shader and the texture levels it names).

    python host.py BUNDLE_DIR -o pixels.npz [--size 256x256]

Writes every output's float pixels, (height, width, channels), top row first as `texgraph render`.
"""
import argparse
import json
from pathlib import Path

import moderngl
import numpy as np
import OpenImageIO as oiio

VERTEX = """#version 330 core
void main() {
    vec2 p = vec2[3](vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0))[gl_VertexID];
    gl_Position = vec4(p, 0.0, 1.0);
}
"""
FILTERS = {name: getattr(moderngl, name) for name in (
    "NEAREST", "LINEAR", "NEAREST_MIPMAP_NEAREST", "LINEAR_MIPMAP_NEAREST", "NEAREST_MIPMAP_LINEAR",
    "LINEAR_MIPMAP_LINEAR")}
WIDTH = {"float": 1, "vec2": 2, "vec3": 3, "vec4": 4}


def read_level(path: Path) -> np.ndarray:
    """A level's float RGBA rows as the file stores them: the first scanline is GL's first row."""
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise SystemExit(f"host: cannot read {path}: {oiio.geterror()}")
    pixels = inp.read_image(0, 0, 0, 4, "float")
    inp.close()
    return np.ascontiguousarray(pixels, dtype=np.float32)


def upload(ctx, bundle: Path, tex: dict):
    """A texture with every level the manifest lists, and the sampler state it gives."""
    levels = [read_level(bundle / level["file"]) for level in tex["levels"]]
    w, h = tex["levels"][0]["size"]
    if tex["target"] == "TEXTURE_2D":
        gltex = ctx.texture((w, h), 4, levels[0].tobytes(), dtype="f4")
    elif tex["target"] in ("TEXTURE_2D_ARRAY", "TEXTURE_3D") and len(levels) == 1:
        depth = tex["levels"][0].get("depth", tex["layers"])
        make = ctx.texture_array if tex["target"] == "TEXTURE_2D_ARRAY" else ctx.texture3d
        gltex = make((w, h, depth), 4, levels[0].tobytes(), dtype="f4")
    else:  # moderngl cannot write the levels of array, 3D and cube textures (glTexImage3D can)
        raise SystemExit(f"host: this host does not bind a mip-mapped {tex['target']}")
    state = tex["sampler_state"]
    # moderngl sets GL_TEXTURE_BASE_LEVEL and MAX_LEVEL only through build_mipmaps; the levels it
    # generates are replaced by the bundle's right after (GL never filters them itself).
    gltex.build_mipmaps(state["base_level"], state["max_level"])
    for d, pixels in enumerate(levels[1:], 1):
        gltex.write(pixels.tobytes(), level=d)
    gltex.filter = (FILTERS[state["min_filter"]], FILTERS[state["mag_filter"]])
    gltex.anisotropy = state["max_anisotropy"]
    gltex.repeat_x = state.get("wrap_s") == "REPEAT"
    gltex.repeat_y = state.get("wrap_t") == "REPEAT"
    return gltex


def draw(bundle: Path, width: int, height: int) -> dict[str, np.ndarray]:
    manifest = json.loads((bundle / "glsl330.json").read_text())
    ctx = moderngl.create_standalone_context(backend="egl", require=330)
    code = (bundle / manifest["glsl"]["files"]["standalone"]).read_text()
    program = ctx.program(vertex_shader=VERTEX, fragment_shader=code)
    for u in manifest["uniforms"]:
        if u["glsl_name"] in program:  # a driver may drop a uniform it proves unused
            program[u["glsl_name"]].value = u["default"]
    for unit, sampler in enumerate(manifest["samplers"]):
        upload(ctx, bundle, sampler["texture"]).use(unit)
        if sampler["glsl_name"] in program:
            program[sampler["glsl_name"]].value = unit
    program[manifest["standalone"]["resolution"]["glsl_name"]].value = (width, height)
    outputs = manifest["standalone"]["fragment_outputs"]
    targets = [ctx.texture((width, height), 4, dtype="f4") for _ in outputs]
    fbo = ctx.framebuffer(color_attachments=targets)
    fbo.use()
    ctx.viewport = (0, 0, width, height)
    ctx.vertex_array(program, []).render(mode=moderngl.TRIANGLES, vertices=3)
    types = {o["name"]: o["glsl_type"] for o in manifest["outputs"]}
    result = {}
    for o in outputs:
        raw = np.frombuffer(fbo.read(components=4, attachment=o["location"], dtype="f4"), dtype=np.float32)
        rows = raw.reshape(height, width, 4)[::-1]  # GL's first row is the bottom one
        result[o["output"]] = np.ascontiguousarray(rows[:, :, :WIDTH[types[o["output"]]]])
    return result


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("bundle", type=Path)
    parser.add_argument("-o", "--out", required=True, type=Path)
    parser.add_argument("--size", default="256x256")
    args = parser.parse_args()
    w, h = (int(n) for n in args.size.lower().split("x"))
    np.savez(args.out, **draw(args.bundle, w, h))
