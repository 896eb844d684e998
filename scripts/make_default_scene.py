#!/usr/bin/env python3
"""Writes assets/default.glb: the embedded default scene.

A Cornell box (2 x 2 x 2, open front) with red/green side walls, a ceiling
area light, a mirror sphere (back left) and a glass sphere (front right).
Conventions as in tests/scenes/README.md: CCW front faces, flat walls with
duplicated vertices, smooth analytic sphere normals, emitters facing down.
Standard library only, so it runs anywhere: python3 scripts/make_default_scene.py
"""
import math, struct, pathlib

from glb import write_glb

positions, normals, indices = [], [], []
meshes, nodes = [], []
buffer_views, accessors = [], []
blob = bytearray()


def add_accessor(data, fmt, comp, typ, count, target, minmax=None):
    global blob
    while len(blob) % 4:
        blob += b"\0"
    off = len(blob)
    blob += struct.pack("<" + fmt * (len(data)), *data)
    buffer_views.append({"buffer": 0, "byteOffset": off, "byteLength": len(blob) - off, "target": target})
    acc = {"bufferView": len(buffer_views) - 1, "componentType": comp, "count": count, "type": typ}
    if minmax:
        acc["min"], acc["max"] = minmax
    accessors.append(acc)
    return len(accessors) - 1


def add_mesh(name, verts, norms, tris, material, extras=None):
    flat_v = [c for v in verts for c in v]
    flat_n = [c for n in norms for c in n]
    flat_i = [i for t in tris for i in t]
    mins = [min(v[k] for v in verts) for k in range(3)]
    maxs = [max(v[k] for v in verts) for k in range(3)]
    pa = add_accessor(flat_v, "f", 5126, "VEC3", len(verts), 34962, (mins, maxs))
    na = add_accessor(flat_n, "f", 5126, "VEC3", len(norms), 34962)
    ia = add_accessor(flat_i, "I", 5125, "SCALAR", len(flat_i), 34963)
    mesh = {"name": name, "primitives": [{"attributes": {"POSITION": pa, "NORMAL": na}, "indices": ia, "material": material, "mode": 4}]}
    if extras:
        mesh["extras"] = extras
    meshes.append(mesh)
    return len(meshes) - 1


def quad(name, a, b, c, d, material):
    """CCW quad a-b-c-d seen from the front."""
    e1 = [b[i] - a[i] for i in range(3)]
    e2 = [d[i] - a[i] for i in range(3)]
    n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]]
    ln = math.sqrt(sum(x * x for x in n))
    n = [x / ln for x in n]
    m = add_mesh(name, [a, b, c, d], [n] * 4, [(0, 1, 2), (0, 2, 3)], material)
    nodes.append({"name": name, "mesh": m})


def sphere_mesh(name, material, rings=48, segments=96):
    verts, norms, tris = [], [], []
    for i in range(rings + 1):
        th = math.pi * i / rings
        for j in range(segments + 1):
            ph = 2 * math.pi * j / segments
            v = [math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph)]
            verts.append(v)
            norms.append(v)
    for i in range(rings):
        for j in range(segments):
            a = i * (segments + 1) + j
            b = a + segments + 1
            if i != 0:
                tris.append((a, b, a + 1))
            if i != rings - 1:
                tris.append((a + 1, b, b + 1))
    return add_mesh(name, verts, norms, tris, material, {"closed_solid": True})


def diffuse(name, rgb):
    return {"name": name, "doubleSided": True, "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}},
            "pbrMetallicRoughness": {"baseColorFactor": rgb + [1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0},
            "extras": {"kit_material_kind": "diffuse"}}


materials = [
    diffuse("white", [0.73, 0.71, 0.68]),
    diffuse("red", [0.63, 0.065, 0.05]),
    diffuse("green", [0.14, 0.45, 0.091]),
    {"name": "light", "doubleSided": True, "emissiveFactor": [1.0, 0.75, 0.4],
     "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}, "KHR_materials_emissive_strength": {"emissiveStrength": 15.0}},
     "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0, "roughnessFactor": 1.0},
     "extras": {"kit_material_kind": "emitter"}},
    {"name": "mirror", "doubleSided": True, "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 1.0, "roughnessFactor": 0.0},
     "extras": {"kit_material_kind": "mirror"}},
    {"name": "glass", "doubleSided": False,
     "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.5},
                    "KHR_materials_volume": {"thicknessFactor": 1.0}},
     "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0, "roughnessFactor": 0.0},
     "extras": {"kit_material_kind": "glass"}},
]
W, H, D = 1.0, 2.0, 1.0  # half width, height, half depth
quad("floor", [-W, 0, D], [W, 0, D], [W, 0, -D], [-W, 0, -D], 0)
quad("ceiling", [-W, H, -D], [W, H, -D], [W, H, D], [-W, H, D], 0)
quad("back_wall", [-W, 0, -D], [W, 0, -D], [W, H, -D], [-W, H, -D], 0)
quad("left_wall", [-W, 0, D], [-W, 0, -D], [-W, H, -D], [-W, H, D], 1)
quad("right_wall", [W, 0, -D], [W, 0, D], [W, H, D], [W, H, -D], 2)
L, y = 0.25, H - 0.01
quad("light", [-L, y, -L], [L, y, -L], [L, y, L], [-L, y, L], 3)
mirror = sphere_mesh("mirror_sphere", 4)
glass = sphere_mesh("glass_sphere", 5)
r = 0.35
nodes.append({"name": "mirror_sphere", "mesh": mirror, "translation": [-0.45, r + 0.001, -0.35], "scale": [r] * 3})
nodes.append({"name": "glass_sphere", "mesh": glass, "translation": [0.45, r + 0.001, 0.25], "scale": [r] * 3})
nodes.append({"name": "camera", "camera": 0, "translation": [0.0, 1.0, 3.9]})

gltf = {
    "asset": {"version": "2.0", "generator": "photonmap scripts/make_default_scene.py"},
    "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_ior", "KHR_materials_specular",
                       "KHR_materials_transmission", "KHR_materials_volume"],
    "scene": 0,
    "scenes": [{"name": "default", "nodes": list(range(len(nodes))), "extras": {"image_width": 480, "image_height": 360}}],
    "nodes": nodes, "meshes": meshes, "materials": materials,
    "cameras": [{"name": "camera", "type": "perspective", "perspective": {"yfov": math.radians(36.0), "aspectRatio": 4 / 3, "znear": 0.001}}],
    "accessors": accessors, "bufferViews": buffer_views, "buffers": [{"byteLength": len(blob)}],
}
path = pathlib.Path(__file__).resolve().parent.parent / "assets" / "default.glb"
print(f"wrote {path} ({write_glb(path, gltf, blob)} bytes)")
