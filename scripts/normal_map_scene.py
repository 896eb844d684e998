#!/usr/bin/env python3
"""A steep normal map against independent renderers: a Lambertian floor
whose normal map ripples along u (slopes up to 50 degrees), under the
uniform white environment (radiance 1, the default light of a file with
no lights of its own), seen from a low three-quarter view so that some
shading normals face away from the camera and many lean past the
geometric horizon.

  python3 scripts/normal_map_scene.py write DIR
      DIR/normal-map.gltf (+ .bin, normal-map.png): the scene, standard
      library only.
  .peer-venv/bin/python scripts/normal_map_scene.py mitsuba DIR [--spp 1024]
      Mitsuba 3 (`twosided(normalmap(diffuse))`, `constant` emitter) renders
      it twice with different seeds: DIR/normal-map.ref-a.exr, ref-b.exr and
      their mean DIR/normal-map.ref.exr; prints the halves' relMSE.
  .peer-venv/bin/python scripts/normal_map_scene.py compare REF.exr OTHER.exr [...]
      Each image's mean (the floor fills the frame) and the share of
      16-pixel tiles whose mean is within 5 % of REF's.

tests/fixtures/normal-map/ holds what `write` and `mitsuba` made (1024 spp
a half, halves relMSE 3.2e-4); the test
`materials::normal_map::a_steep_normal_map_reads_as_mitsuba_reads_it`
renders it with pt and compares it with that image.
Cycles' opinion: ../shared/tools/setup-cycles.sh, then
  .cycles-venv/bin/python ../shared/tools/cycles.py DIR/normal-map.gltf OUT.exr --spp 1024 --env uniform
"""
import json, math, os, struct, sys, zlib

W, H = 192, 144
TEX_W, TEX_H = 1024, 4
RIPPLES = 32
HALF = 4.0  # the floor is x, z in [-HALF, HALF]
MAX_SLOPE_DEG = 50.0
ALBEDO = 0.8


def png(path, w, h, rows):
    """8-bit RGB PNG from `rows` (h lists of w (r, g, b) byte triples)."""
    raw = b"".join(b"\0" + bytes(c for px in row for c in px) for row in rows)
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    body = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
    body += chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b"")
    open(path, "wb").write(body)


def normal_texel(u):
    """Tangent-space normal at texture coordinate u: a slope of
    MAX_SLOPE_DEG * sin(2 pi RIPPLES u) along the tangent, encoded."""
    th = math.radians(MAX_SLOPE_DEG) * math.sin(2 * math.pi * RIPPLES * u)
    n = (-math.sin(th), 0.0, math.cos(th))
    return tuple(min(255, max(0, round((c + 1) / 2 * 255))) for c in n)


def write(d):
    os.makedirs(d, exist_ok=True)
    row = [normal_texel((i + 0.5) / TEX_W) for i in range(TEX_W)]
    png(os.path.join(d, "normal-map.png"), TEX_W, TEX_H, [row] * TEX_H)
    # Floor x, z in [-HALF, HALF] at y = 0, normal +y; u along +x, v along +z.
    P = [(x * HALF, 0, z * HALF) for x, z in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    N = [(0, 1, 0)] * 4
    UV = [(0, 0), (1, 0), (1, 1), (0, 1)]
    I = [0, 2, 1, 0, 3, 2]  # counter-clockwise seen from +y
    blob = b"".join(struct.pack("<3f", *p) for p in P) + b"".join(struct.pack("<3f", *n) for n in N)
    blob += b"".join(struct.pack("<2f", *t) for t in UV) + struct.pack("<6H", *I) + b"\0\0"
    open(os.path.join(d, "normal-map.bin"), "wb").write(blob)
    eye, target = (1.0, 1.0, 1.0), (0.0, 0.0, 0.0)
    gltf = {
        "asset": {"version": "2.0", "generator": "scripts/normal_map_scene.py"},
        "extensionsUsed": ["KHR_materials_specular"],
        "scene": 0,
        "scenes": [{"nodes": [0, 1], "extras": {"image_width": W, "image_height": H}}],
        "nodes": [{"mesh": 0}, {"camera": 0, "matrix": look_at(eye, target)}],
        "cameras": [{"type": "perspective", "perspective": {"yfov": math.radians(40), "aspectRatio": W / H, "znear": 0.01}}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2}, "indices": 3, "material": 0}]}],
        "materials": [{
            "name": "rippled floor",
            "pbrMetallicRoughness": {"baseColorFactor": [ALBEDO, ALBEDO, ALBEDO, 1], "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "normalTexture": {"index": 0},
            # No specular layer: a Lambertian floor in every renderer.
            "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}},
        }],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9729, "minFilter": 9729}],
        "images": [{"uri": "normal-map.png"}],
        "buffers": [{"uri": "normal-map.bin", "byteLength": len(blob)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 48},
            {"buffer": 0, "byteOffset": 96, "byteLength": 32},
            {"buffer": 0, "byteOffset": 128, "byteLength": 12},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-HALF, 0, -HALF], "max": [HALF, 0, HALF]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
    }
    json.dump(gltf, open(os.path.join(d, "normal-map.gltf"), "w"), indent=1)


def look_at(eye, target):
    """Column-major glTF node matrix of a camera at `eye` looking at `target`, +y up."""
    f = [t - e for t, e in zip(target, eye)]
    f = [c / math.sqrt(sum(x * x for x in f)) for c in f]
    z = [-c for c in f]
    x = [z[2], 0.0, -z[0]]  # up x z with up = +y
    n = math.sqrt(sum(c * c for c in x))
    x = [c / n for c in x]
    y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
    return x + [0] + y + [0] + z + [0] + list(eye) + [1]


def mitsuba_dict(d, work):
    import mitsuba as mi
    import numpy as np
    g = json.load(open(os.path.join(d, "normal-map.gltf")))
    M = np.array(g["nodes"][1]["matrix"], float).reshape(4, 4).T
    C = np.eye(4)
    C[:3, :3] = M[:3, :3] @ np.diag([-1.0, 1.0, -1.0])  # glTF looks down -Z; Mitsuba +Z, +X left
    C[:3, 3] = M[:3, 3]
    ply = os.path.join(work, "floor.ply")
    hdr = ("ply\nformat binary_little_endian 1.0\nelement vertex 4\n"
           + "".join(f"property float {p}\n" for p in ("x", "y", "z", "nx", "ny", "nz", "u", "v"))
           + "element face 2\nproperty list uchar uint vertex_indices\nend_header\n")
    verts = [(x * HALF, 0, z * HALF, 0, 1, 0, (x + 1) / 2, (z + 1) / 2) for x, z in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    with open(ply, "wb") as f:
        f.write(hdr.encode())
        for v in verts:
            f.write(struct.pack("<8f", *v))
        for t in ((0, 2, 1), (0, 3, 2)):
            f.write(struct.pack("<B3I", 3, *t))
    return {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": 64, "rr_depth": 16},
        "sensor": {"type": "perspective", "fov_axis": "y", "fov": 40.0, "near_clip": 0.001, "far_clip": 1e4,
                   "to_world": mi.ScalarTransform4f(C.tolist()),
                   "sampler": {"type": "independent", "sample_count": 1},
                   "film": {"type": "hdrfilm", "width": W, "height": H, "rfilter": {"type": "box"},
                            "pixel_format": "rgb", "component_format": "float32"}},
        "env": {"type": "constant", "radiance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}},
        "floor": {"type": "ply", "filename": ply, "face_normals": False, "bsdf": {
            "type": "twosided", "bsdf": {"type": "normalmap",
                "normalmap": {"type": "bitmap", "filename": os.path.join(d, "normal-map.png"), "raw": True,
                              "filter_type": "bilinear"},
                "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [ALBEDO] * 3}}}}},
    }


def mitsuba(d, spp):
    import tempfile
    import mitsuba as mi
    import numpy as np
    mi.set_variant("llvm_ad_rgb")
    with tempfile.TemporaryDirectory() as work:
        scene = mi.load_dict(mitsuba_dict(d, work))
        halves = []
        for base in (1, 1000001):
            acc, n, k = None, 0, 0
            while n < spp:
                c = min(64, spp - n)
                img = np.array(mi.render(scene, spp=c, seed=base + k), dtype=np.float64)[..., :3]
                acc = img * c if acc is None else acc + img * c
                n += c
                k += 1
            halves.append(acc / n)
    # Half floats: a tenth of a per cent, far under what the test resolves.
    for name, img in (("ref-a", halves[0]), ("ref-b", halves[1]), ("ref", (halves[0] + halves[1]) / 2)):
        mi.Bitmap(img.astype(np.float16)).write(os.path.join(d, f"normal-map.{name}.exr"))
    a, b = halves
    print(f"halves relMSE {np.mean((a - b) ** 2 / (((a + b) / 2) ** 2 + 0.01)):.3e}; mean {((a + b) / 2).mean():.4f}")


def compare(ref_path, others):
    import mitsuba as mi
    import numpy as np
    load = lambda p: np.array(mi.Bitmap(p), dtype=np.float64)[..., :3]
    ref = load(ref_path)
    def tiles(img):
        h, w = img.shape[0] // 16 * 16, img.shape[1] // 16 * 16
        return img[:h, :w].mean(axis=2).reshape(h // 16, 16, w // 16, 16).mean(axis=(1, 3))
    rt = tiles(ref)
    print(f"{ref_path}: mean {ref.mean():.4f}")
    for p in others:
        x = load(p)
        t = tiles(x)
        ok = np.mean(np.abs(t / rt - 1) <= 0.05)
        print(f"{p}: mean {x.mean():.4f} ({x.mean() / ref.mean() - 1:+.2%}), tiles within 5 %: {ok:.0%}, "
              f"worst tile {np.max(np.abs(t / rt - 1)):.1%}")


if __name__ == "__main__":
    cmd = sys.argv[1] if len(sys.argv) > 1 else ""
    if cmd == "write" and len(sys.argv) == 3:
        write(sys.argv[2])
    elif cmd == "mitsuba" and len(sys.argv) in (3, 5):
        mitsuba(sys.argv[2], int(sys.argv[4]) if len(sys.argv) == 5 else 1024)
    elif cmd == "compare" and len(sys.argv) >= 4:
        compare(sys.argv[2], sys.argv[3:])
    else:
        sys.exit(__doc__)
