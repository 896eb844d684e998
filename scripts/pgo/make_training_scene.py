#!/usr/bin/env python3
"""Writes scripts/pgo/textured.glb: the profile-guided build's second
training scene, for the code the kit scenes never run.

The kit scenes (tests/scenes) are untextured Lambertian, mirror and glass
surfaces lit by area or point lights. A profile of those alone would mark
everything else cold, and real assets would render slower. This scene has
what they lack, each on one object of an open box:
  - floor: base-colour, normal and metallic-roughness textures (the
    glTF metallic-roughness BSDF, with a tangent frame from MikkTSpace);
  - back wall: vertex colours (COLOR_0);
  - a cut-out quad: base-colour alpha with alphaMode MASK;
  - a ceiling light with an emissive texture;
  - a glass box (transmission, ior 1.5, absorbing volume).
Standard library only: python3 scripts/pgo/make_training_scene.py
"""
import math, pathlib, struct, sys, zlib

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent))
from glb import write_glb  # noqa: E402 (scripts/glb.py)

blob = bytearray()
buffer_views, accessors, meshes, nodes = [], [], [], []


def align():
    while len(blob) % 4:
        blob.append(0)


def view(data, target=None):
    align()
    off = len(blob)
    blob.extend(data)
    v = {"buffer": 0, "byteOffset": off, "byteLength": len(data)}
    if target:
        v["target"] = target
    buffer_views.append(v)
    return len(buffer_views) - 1


def accessor(values, width, typ, comp=5126, fmt="f", target=34962, minmax=False):
    flat = [c for v in values for c in (v if isinstance(v, (list, tuple)) else [v])]
    acc = {"bufferView": view(struct.pack("<%d%s" % (len(flat), fmt), *flat), target),
           "componentType": comp, "count": len(values), "type": typ}
    if minmax:
        acc["min"] = [min(v[k] for v in values) for k in range(width)]
        acc["max"] = [max(v[k] for v in values) for k in range(width)]
    accessors.append(acc)
    return len(accessors) - 1


def png(w, h, pixel, channels):
    """A PNG of `w` x `h` 8-bit pixels, `pixel(x, y)` a tuple of `channels`."""
    raw = b"".join(b"\0" + bytes(c for x in range(w) for c in pixel(x, y)) for y in range(h))
    colour = {3: 2, 4: 6}[channels]

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


images = []


def image(data):
    images.append({"bufferView": view(data), "mimeType": "image/png"})
    return len(images) - 1


def quad(corner, du, dv, normal, uv_scale=1.0, colors=None):
    """Two triangles over corner + s*du + t*dv, s, t in [0, 1]."""
    p = [[corner[k] + s * du[k] + t * dv[k] for k in range(3)] for s, t in ((0, 0), (1, 0), (1, 1), (0, 1))]
    uv = [[s * uv_scale, (1 - t) * uv_scale] for s, t in ((0, 0), (1, 0), (1, 1), (0, 1))]
    return p, [normal] * 4, uv, [0, 1, 2, 0, 2, 3], colors


def box(lo, hi):
    """A closed box with outward faces (CCW seen from outside)."""
    ps, ns, uvs, idx = [], [], [], []
    x0, y0, z0 = lo
    x1, y1, z1 = hi
    faces = [
        ((x1, y0, z0), (0, 0, z1 - z0), (0, y1 - y0, 0), (1, 0, 0)),
        ((x0, y0, z1), (0, 0, z0 - z1), (0, y1 - y0, 0), (-1, 0, 0)),
        ((x0, y1, z1), (x1 - x0, 0, 0), (0, 0, z0 - z1), (0, 1, 0)),
        ((x0, y0, z0), (x1 - x0, 0, 0), (0, 0, z1 - z0), (0, -1, 0)),
        ((x0, y0, z1), (x1 - x0, 0, 0), (0, y1 - y0, 0), (0, 0, 1)),
        ((x1, y0, z0), (x0 - x1, 0, 0), (0, y1 - y0, 0), (0, 0, -1)),
    ]
    for corner, du, dv, n in faces:
        p, nn, uv, tri, _ = quad(corner, du, dv, n)
        base = len(ps)
        ps += p
        ns += nn
        uvs += uv
        idx += [base + i for i in tri]
    return ps, ns, uvs, idx, None


def mesh(name, geometry, material):
    p, n, uv, idx, colors = geometry
    attrs = {"POSITION": accessor(p, 3, "VEC3", minmax=True), "NORMAL": accessor(n, 3, "VEC3"),
             "TEXCOORD_0": accessor(uv, 2, "VEC2")}
    if colors:
        attrs["COLOR_0"] = accessor(colors, 4, "VEC4")
    prim = {"attributes": attrs, "indices": accessor(idx, 1, "SCALAR", 5125, "I", 34963), "material": material}
    meshes.append({"name": name, "primitives": [prim]})
    nodes.append({"name": name, "mesh": len(meshes) - 1})


checker = image(png(16, 16, lambda x, y: (200, 190, 170) if (x // 4 + y // 4) % 2 else (60, 90, 140), 3))


def bump(x, y):
    # Normals tilted along x in a sine, in tangent space (0.5 + 0.5 n).
    a = 0.4 * math.sin(2 * math.pi * x / 16)
    return (int(127.5 + 127.5 * math.sin(a)), 128, int(127.5 + 127.5 * math.cos(a)))


normal_map = image(png(16, 16, bump, 3))
# glTF: roughness in G, metallic in B.
metal_rough = image(png(16, 16, lambda x, y: (0, 40 + 12 * x, 255 if y < 4 else 0), 3))
leaf = image(png(16, 16, lambda x, y: (70, 160, 60, 255 if (x - 8) ** 2 + (y - 8) ** 2 < 40 else 0), 4))
glow = image(png(8, 8, lambda x, y: (255, 230 - 20 * y, 120 + 15 * x), 3))
textures = [{"source": i} for i in range(len(images))]

materials = [
    {"name": "floor", "pbrMetallicRoughness": {
        "baseColorTexture": {"index": checker}, "metallicFactor": 1.0, "roughnessFactor": 1.0,
        "metallicRoughnessTexture": {"index": metal_rough}},
     "normalTexture": {"index": normal_map, "scale": 1.0}},
    {"name": "wall", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0,
                                              "roughnessFactor": 1.0},
     "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}}},
    {"name": "leaf", "alphaMode": "MASK", "alphaCutoff": 0.5, "doubleSided": True,
     "pbrMetallicRoughness": {"baseColorTexture": {"index": leaf}, "metallicFactor": 0.0, "roughnessFactor": 0.8}},
    {"name": "light", "emissiveFactor": [1.0, 1.0, 1.0], "emissiveTexture": {"index": glow},
     "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 12.0}},
     "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0}},
    {"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0,
                                               "roughnessFactor": 0.0},
     "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.5},
                    "KHR_materials_volume": {"thicknessFactor": 0.3, "attenuationDistance": 0.5,
                                             "attenuationColor": [0.7, 0.9, 0.8]}}},
]

mesh("floor", quad((-1, 0, 1), (2, 0, 0), (0, 0, -2), (0, 1, 0), uv_scale=3.0), 0)
wall_colors = [[1.0, 0.6, 0.6, 1.0], [0.6, 1.0, 0.6, 1.0], [0.6, 0.6, 1.0, 1.0], [1.0, 1.0, 0.6, 1.0]]
p, n, uv, idx, _ = quad((-1, 0, -1), (2, 0, 0), (0, 2, 0), (0, 0, 1))
mesh("back wall", (p, n, uv, idx, wall_colors), 1)
mesh("leaf", quad((-0.8, 0.2, -0.3), (0.7, 0, 0.2), (0, 0.9, 0), (-0.27, 0, 0.96)), 2)
mesh("light", quad((-0.4, 1.99, 0.4), (0, 0, -0.8), (0.8, 0, 0), (0, -1, 0)), 3)
mesh("glass box", box((0.1, 0.0, -0.4), (0.7, 0.6, 0.2)), 4)
nodes.append({"name": "camera", "camera": 0, "translation": [0.0, 1.0, 3.6]})

gltf = {
    "asset": {"version": "2.0", "generator": "scripts/pgo/make_training_scene.py"},
    "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_ior", "KHR_materials_specular",
                       "KHR_materials_transmission", "KHR_materials_volume"],
    "scene": 0,
    "scenes": [{"name": "pgo training", "nodes": list(range(len(nodes))),
                "extras": {"image_width": 160, "image_height": 120}}],
    "nodes": nodes, "meshes": meshes, "materials": materials, "textures": textures, "images": images,
    "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "aspectRatio": 4 / 3, "znear": 0.01}}],
    "accessors": accessors, "bufferViews": buffer_views,
}
align()
gltf["buffers"] = [{"byteLength": len(blob)}]
out = pathlib.Path(__file__).with_name("textured.glb")
print(f"wrote {out} ({write_glb(out, gltf, blob)} bytes)")
