#!/usr/bin/env python3
"""Hard-indirect scenes: rooms whose light reaches most surfaces through a
small, bright, directly lit patch. One Python description per scene emits
both the glTF file (kit conventions, tests/scenes/README.md) and the
Mitsuba 3 scene, so the two cannot drift.

  python3 scripts/hard_indirect.py write DIR [NAME]
      DIR/NAME.gltf, .bin and the sidecar .json (standard library only).
  .peer-venv/bin/python scripts/hard_indirect.py reference DIR NAME SPP
      Mitsuba 3 renders the scene twice (`path`, or the scene's
      `reference_integrator`), SPP/2 samples a half with
      different seeds: DIR/NAME.ref-a.exr, .ref-b.exr, their mean
      DIR/NAME.ref.exr; the sidecar gets the halves' relMSE (the noise
      floor, as the kit's sidecars have it).
  .peer-venv/bin/python scripts/hard_indirect.py race DIR NAME SECONDS [--bin B] [--method M] [-- ARGS]
      Equal wall time, as ../shared/tools/peer.py race: `photonmap render`
      timed whole, then Mitsuba `path` for that long; both relMSE against
      DIR/NAME.ref.exr, the excess over the reference's floor, `ratio:` last.

Scenes:
  lamp-shade  a closed room lit only by a point light inside a square lamp
              shade open at the bottom: the light sees the shade's inside
              and a patch of floor; a rough white metal sphere (GGX,
              roughness 0.3, Fresnel 1) and a low box stand in the room.

peer.py cannot convert these (it knows the kit's four materials only).
"""
import json, math, os, struct, subprocess, sys, tempfile, time

W, H = 320, 240


# --- geometry: triangle meshes as (positions, normals, indices) -------------

def quad(a, b, c, d):
    """Two triangles a b c, a c d; flat normal by the right-hand rule."""
    u = [b[i] - a[i] for i in range(3)]
    v = [c[i] - a[i] for i in range(3)]
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    l = math.sqrt(sum(x * x for x in n))
    n = [x / l for x in n]
    return [a, b, c, d], [n] * 4, [0, 1, 2, 0, 2, 3]


def merge(*meshes):
    P, N, I = [], [], []
    for p, n, i in meshes:
        I += [k + len(P) for k in i]
        P += p
        N += n
    return P, N, I


def box(lo, hi):
    """A closed box, faces outward."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    return merge(
        quad((x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)),  # +z
        quad((x1, y0, z0), (x0, y0, z0), (x0, y1, z0), (x1, y1, z0)),  # -z
        quad((x1, y0, z1), (x1, y0, z0), (x1, y1, z0), (x1, y1, z1)),  # +x
        quad((x0, y0, z0), (x0, y0, z1), (x0, y1, z1), (x0, y1, z0)),  # -x
        quad((x0, y1, z1), (x1, y1, z1), (x1, y1, z0), (x0, y1, z0)),  # +y
        quad((x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)),  # -y
    )


def room(lo, hi):
    """The six walls of a closed room, faces inward: floor, ceiling, then
    the walls at -z, +z, -x, +x, each its own mesh."""
    (x0, y0, z0), (x1, y1, z1) = lo, hi
    return [
        quad((x0, y0, z0), (x0, y0, z1), (x1, y0, z1), (x1, y0, z0)),
        quad((x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)),
        quad((x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)),
        quad((x1, y0, z1), (x0, y0, z1), (x0, y1, z1), (x1, y1, z1)),
        quad((x0, y0, z1), (x0, y0, z0), (x0, y1, z0), (x0, y1, z1)),
        quad((x1, y0, z0), (x1, y0, z1), (x1, y1, z1), (x1, y1, z0)),
    ]


def sphere(c, r, nu=64, nv=32):
    """A UV sphere with smooth normals."""
    P, N, I = [], [], []
    for j in range(nv + 1):
        th = math.pi * j / nv
        for i in range(nu + 1):
            ph = 2 * math.pi * i / nu
            n = (math.sin(th) * math.cos(ph), math.cos(th), -math.sin(th) * math.sin(ph))
            N.append(n)
            P.append(tuple(c[k] + r * n[k] for k in range(3)))
    for j in range(nv):
        for i in range(nu):
            a, b = j * (nu + 1) + i, (j + 1) * (nu + 1) + i
            if j > 0:
                I += [a, b, a + 1]
            if j < nv - 1:
                I += [a + 1, b, b + 1]
    return P, N, I


def shade(cx, cz, bottom, top, y0, y1):
    """A square lamp shade, `bottom` and `top` its half-widths: four
    sloped sides and a top, open at the bottom."""
    b = [(cx + sx * bottom, y0, cz + sz * bottom) for sx, sz in ((-1, 1), (1, 1), (1, -1), (-1, -1))]
    t = [(cx + sx * top, y1, cz + sz * top) for sx, sz in ((-1, 1), (1, 1), (1, -1), (-1, -1))]
    sides = [quad(b[i], b[(i + 1) % 4], t[(i + 1) % 4], t[i]) for i in range(4)]
    return merge(*sides, quad(t[0], t[1], t[2], t[3]))


# --- the scenes --------------------------------------------------------------

def diffuse(rgb):
    return {"kind": "diffuse", "rgb": rgb}


def lamp_shade():
    walls = room((-2.0, 0.0, -2.5), (2.0, 2.6, 2.5))
    colours = [(0.7, 0.65, 0.55), (0.8, 0.8, 0.8), (0.75, 0.75, 0.7), (0.75, 0.75, 0.75),
               (0.35, 0.45, 0.7), (0.75, 0.7, 0.5)]
    names = ["floor", "ceiling", "back_wall", "front_wall", "left_wall", "right_wall"]
    shapes = [(n, m, diffuse(c)) for n, m, c in zip(names, walls, colours)]
    shapes += [
        ("shade", shade(0.5, -0.6, 0.3, 0.1, 1.6, 1.95), diffuse((0.75, 0.7, 0.6))),
        ("metal_sphere", sphere((-0.8, 0.4005, -0.5), 0.4), {"kind": "rough_metal", "roughness": 0.3}),
        ("box", box((1.0, 0.001, 0.3), (1.7, 0.6, 1.1)), diffuse((0.6, 0.3, 0.2))),
    ]
    return {
        "name": "lamp-shade",
        "shapes": shapes,
        "point_lights": [{"position": (0.5, 1.87, -0.6), "color": (1.0, 0.85, 0.65), "intensity": 10.0}],
        # Light tracing: 13x path's efficiency here (halves at equal time),
        # and unbiased: no ideal specular surface is in view.
        "reference_integrator": "ptracer",
        "camera": {"position": (0.0, 1.4, 2.3), "target": (0.0, 0.9, -1.0), "up": (0, 1, 0), "yfov_deg": 60.0},
        "description": "Closed room 4 x 2.6 x 5, lit only by a point light inside a square lamp shade "
                       "(0.6 wide at the bottom, 0.2 at the top, 0.35 tall) open at the bottom; a rough white "
                       "metal sphere (r 0.4, GGX roughness 0.3, Fresnel 1) and a low box on the floor.",
        "tests": "Hard indirect light: the light sees only the shade's inside and a floor patch below it; "
                 "everything else is lit by light from those two (one bounce or more).",
    }


def wall_x(x, z0, z1, y0, y1, hole):
    """The wall x = const from z0 to z1, y0 to y1, facing +x, with the
    rectangular hole (hz0, hz1, hy0, hy1): four quads around it."""
    hz0, hz1, hy0, hy1 = hole
    q = lambda za, zb, ya, yb: quad((x, ya, zb), (x, ya, za), (x, yb, za), (x, yb, zb))
    return merge(q(z0, hz0, y0, y1), q(hz1, z1, y0, y1), q(hz0, hz1, y0, hy0), q(hz0, hz1, hy1, y1))


def sun_window():
    lo, hi = (-2.0, 0.0, -2.5), (2.0, 2.6, 2.5)
    floor, ceiling, back, front, _, right = room(lo, hi)
    window = (-1.2, -0.4, 0.9, 1.7)
    shapes = [
        ("floor", floor, diffuse((0.65, 0.55, 0.45))),
        ("ceiling", ceiling, diffuse((0.8, 0.8, 0.8))),
        ("back_wall", back, diffuse((0.75, 0.75, 0.7))),
        ("front_wall", front, diffuse((0.75, 0.75, 0.75))),
        ("window_wall", wall_x(-2.0, -2.5, 2.5, 0.0, 2.6, window), diffuse((0.7, 0.72, 0.75))),
        ("right_wall", right, diffuse((0.7, 0.5, 0.4))),
        ("table", box((0.6, 0.001, -2.0), (1.4, 0.75, -1.2)), diffuse((0.45, 0.3, 0.2))),
        ("cabinet", box((1.5, 0.001, 0.2), (1.95, 1.2, 1.2)), diffuse((0.3, 0.4, 0.55))),
    ]
    return {
        "name": "sun-window",
        "shapes": shapes,
        "point_lights": [],
        # Travelling into the room through the window, from high on the left.
        "directional_lights": [{"direction": (1.0, -0.8, 0.25), "color": (1.0, 0.93, 0.85), "intensity": 25.0}],
        "environment": (0.6, 0.8, 1.1),
        "reference_integrator": "ptracer",
        "camera": {"position": (1.6, 1.5, 2.2), "target": (-1.5, 0.7, -0.8), "up": (0, 1, 0), "yfov_deg": 60.0},
        "description": "Closed room 4 x 2.6 x 5 with one window 0.8 x 0.8 in its left wall; lit only by a sun "
                       "(directional, through the window onto the floor) and a uniform blue sky seen through "
                       "the window; a table and a cabinet.",
        "tests": "Hard indirect light: the sunlit patch on the floor and the window's sky light the room; "
                 "almost every photon lands on the outside of the room.",
    }


def wall_z(z, x0, x1, y0, y1, hole):
    """The wall z = const, with the rectangular hole (hx0, hx1, hy0, hy1)."""
    hx0, hx1, hy0, hy1 = hole
    q = lambda xa, xb, ya, yb: quad((xa, ya, z), (xb, ya, z), (xb, yb, z), (xa, yb, z))
    parts = [q(x0, hx0, y0, y1), q(hx1, x1, y0, y1), q(hx0, hx1, hy1, y1)]
    if hy0 > y0:
        parts.append(q(hx0, hx1, y0, hy0))
    return merge(*parts)


def slab(o, u, v, w):
    """The box o + a u + b v + c w, a, b, c in [0, 1]."""
    c = lambda a, b, k: tuple(o[i] + a * u[i] + b * v[i] + k * w[i] for i in range(3))
    return merge(
        quad(c(0, 0, 0), c(1, 0, 0), c(1, 1, 0), c(0, 1, 0)), quad(c(0, 0, 1), c(0, 1, 1), c(1, 1, 1), c(1, 0, 1)),
        quad(c(0, 0, 0), c(0, 1, 0), c(0, 1, 1), c(0, 0, 1)), quad(c(1, 0, 0), c(1, 0, 1), c(1, 1, 1), c(1, 1, 0)),
        quad(c(0, 0, 0), c(0, 0, 1), c(1, 0, 1), c(1, 0, 0)), quad(c(0, 1, 0), c(1, 1, 0), c(1, 1, 1), c(0, 1, 1)),
    )


def emitter(rgb):
    return {"kind": "emitter", "rgb": rgb}


def door():
    lo, hi = (-2.0, 0.0, -3.0), (2.0, 2.6, 4.0)
    floor, ceiling, back, front, left, right = room(lo, hi)
    doorway = (0.6, 1.5, 0.0, 2.1)
    # The leaf hinged at the doorway's right post, opened 60 degrees into the lit room.
    a = math.radians(60)
    leaf = slab((1.5, 0.001, 0.0), (-0.9 * math.cos(a), 0, -0.9 * math.sin(a)), (0, 2.08, 0),
                (0.04 * math.sin(a), 0, -0.04 * math.cos(a)))
    y = 2.59
    panel = quad((-1.3, y, -1.8), (-0.7, y, -1.8), (-0.7, y, -1.2), (-1.3, y, -1.2))  # faces down
    shapes = [
        ("floor", floor, diffuse((0.6, 0.55, 0.5))),
        ("ceiling", ceiling, diffuse((0.8, 0.8, 0.8))),
        ("far_wall", back, diffuse((0.75, 0.7, 0.6))),
        ("near_wall", front, diffuse((0.75, 0.75, 0.75))),
        ("left_wall", left, diffuse((0.45, 0.55, 0.7))),
        ("right_wall", right, diffuse((0.75, 0.7, 0.55))),
        ("partition", wall_z(0.0, -2.0, 2.0, 0.0, 2.6, doorway), diffuse((0.8, 0.78, 0.74))),
        ("door_leaf", leaf, diffuse((0.55, 0.4, 0.3))),
        ("ceiling_light", panel, emitter((60.0, 54.0, 44.0))),
        ("sofa", box((-1.9, 0.001, 1.6), (-1.1, 0.5, 3.4)), diffuse((0.5, 0.25, 0.2))),
    ]
    return {
        "name": "door",
        "shapes": shapes,
        "point_lights": [],
        "reference_integrator": "path",
        "camera": {"position": (-1.4, 1.5, 3.8), "target": (0.9, 0.9, 0.0), "up": (0, 1, 0), "yfov_deg": 60.0},
        "description": "Two rooms 4 x 2.6 (5 and 3 deep) joined by a doorway 0.9 x 2.1 whose door stands 60 "
                       "degrees open into the far room; a ceiling panel 0.6 x 0.6 in the far room is the only "
                       "light; the camera is in the near room.",
        "tests": "Hard indirect light: the near room is lit only through the doorway, by light that has "
                 "bounced in the far room at least once.",
    }


SCENES = {"lamp-shade": lamp_shade, "sun-window": sun_window, "door": door}


# --- glTF --------------------------------------------------------------------

def look_at(eye, target, up=(0, 1, 0)):
    """Column-major glTF node matrix of a camera at `eye` looking at `target`."""
    f = [t - e for t, e in zip(target, eye)]
    f = [c / math.sqrt(sum(x * x for x in f)) for c in f]
    z = [-c for c in f]
    x = [up[1] * z[2] - up[2] * z[1], up[2] * z[0] - up[0] * z[2], up[0] * z[1] - up[1] * z[0]]
    n = math.sqrt(sum(c * c for c in x))
    x = [c / n for c in x]
    y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
    return x + [0] + y + [0] + z + [0] + list(eye) + [1]


def gltf_material(name, m):
    if m["kind"] == "diffuse":
        return {"name": name, "doubleSided": True,
                "extensions": {"KHR_materials_specular": {"specularFactor": 0.0}},
                "pbrMetallicRoughness": {"baseColorFactor": list(m["rgb"]) + [1.0], "metallicFactor": 0.0,
                                         "roughnessFactor": 1.0},
                "extras": {"kit_material_kind": "diffuse"}}
    if m["kind"] == "emitter":
        peak = max(m["rgb"])
        return {"name": name, "doubleSided": True, "emissiveFactor": [c / peak for c in m["rgb"]],
                "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": peak},
                               "KHR_materials_specular": {"specularFactor": 0.0}},
                "pbrMetallicRoughness": {"baseColorFactor": [0.0, 0.0, 0.0, 1.0], "metallicFactor": 0.0,
                                         "roughnessFactor": 1.0},
                "extras": {"kit_material_kind": "emitter", "emission": list(m["rgb"])}}
    if m["kind"] == "rough_metal":
        return {"name": name, "doubleSided": True,
                "pbrMetallicRoughness": {"baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 1.0,
                                         "roughnessFactor": m["roughness"]},
                "extras": {"kit_material_kind": "rough_metal"}}
    raise ValueError(m["kind"])


def write(d, s):
    os.makedirs(d, exist_ok=True)
    name = s["name"]
    blob, views, accessors, meshes, nodes, materials = b"", [], [], [], [], []

    def add(data, count, kind, ctype, **extra):
        nonlocal blob
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
        blob += data + b"\0" * (-len(data) % 4)
        accessors.append({"bufferView": len(views) - 1, "componentType": ctype, "count": count, "type": kind, **extra})
        return len(accessors) - 1

    for sname, (P, N, I), m in s["shapes"]:
        lo = [min(p[k] for p in P) for k in range(3)]
        hi = [max(p[k] for p in P) for k in range(3)]
        pa = add(b"".join(struct.pack("<3f", *p) for p in P), len(P), "VEC3", 5126, min=lo, max=hi)
        na = add(b"".join(struct.pack("<3f", *n) for n in N), len(N), "VEC3", 5126)
        ia = add(struct.pack(f"<{len(I)}I", *I), len(I), "SCALAR", 5125)
        materials.append(gltf_material(sname, m))
        meshes.append({"name": sname, "primitives": [{"attributes": {"POSITION": pa, "NORMAL": na}, "indices": ia,
                                                      "material": len(materials) - 1}]})
        nodes.append({"name": sname, "mesh": len(meshes) - 1})
    cam = s["camera"]
    nodes.append({"name": "camera", "camera": 0, "matrix": look_at(cam["position"], cam["target"], cam["up"])})
    lights = []
    for i, L in enumerate(s["point_lights"]):
        lights.append({"name": f"point_light_{i}", "type": "point", "color": list(L["color"]), "intensity": L["intensity"]})
        nodes.append({"name": f"point_light_{i}", "translation": list(L["position"]),
                      "extensions": {"KHR_lights_punctual": {"light": len(lights) - 1}}})
    for i, L in enumerate(s.get("directional_lights", [])):
        lights.append({"name": f"sun_{i}", "type": "directional", "color": list(L["color"]), "intensity": L["intensity"]})
        dv = L["direction"]
        # A light shines down its node's -Z: a node looking along dv.
        nodes.append({"name": f"sun_{i}", "matrix": look_at((0, 0, 0), dv, (0, 1, 0) if abs(dv[1]) < 0.99 else (1, 0, 0)),
                      "extensions": {"KHR_lights_punctual": {"light": len(lights) - 1}}})
    extras = {"image_width": W, "image_height": H, "units": "linear RGB radiometric, arbitrary consistent units"}
    if "environment" in s:
        extras["environment"] = {"uniform": list(s["environment"])}
    g = {
        "asset": {"version": "2.0", "generator": "scripts/hard_indirect.py"},
        "extensionsUsed": ["KHR_materials_specular"] + (["KHR_lights_punctual"] if lights else [])
                          + (["KHR_materials_emissive_strength"] if any(m["kind"] == "emitter" for _, _, m in s["shapes"]) else []),
        **({"extensions": {"KHR_lights_punctual": {"lights": lights}}} if lights else {}),
        "scene": 0,
        "scenes": [{"name": name, "nodes": list(range(len(nodes))),
                    "extras": extras}],
        "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": math.radians(cam["yfov_deg"]), "aspectRatio": W / H,
                                                             "znear": 0.001}}],
        "meshes": meshes, "materials": materials,
        "buffers": [{"uri": f"{name}.bin", "byteLength": len(blob)}],
        "bufferViews": views, "accessors": accessors,
    }
    open(os.path.join(d, f"{name}.bin"), "wb").write(blob)
    json.dump(g, open(os.path.join(d, f"{name}.gltf"), "w"), indent=1)
    side = os.path.join(d, f"{name}.json")
    old = json.load(open(side)) if os.path.exists(side) else {}
    meta = {"scene": name, "gltf": f"{name}.gltf", "width": W, "height": H,
            "camera": {**cam, "aspect_ratio": W / H}, "description": s["description"], "tests": s["tests"],
            "generator": "scripts/hard_indirect.py"}
    meta.update({k: old[k] for k in ("reference", "image_mean_rgb") if k in old})
    json.dump(meta, open(side, "w"), indent=1)


# --- Mitsuba -----------------------------------------------------------------

def mitsuba_dict(s, work, integrator="path", spp_per_pass=1):
    import mitsuba as mi
    import numpy as np
    d = {"type": "scene", "integrator": {"type": integrator, "max_depth": 64, "rr_depth": 16}}
    for k, (sname, (P, N, I), m) in enumerate(s["shapes"]):
        fn = os.path.join(work, f"{k:03d}.ply")
        hdr = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(P)}\n"
               + "".join(f"property float {p}\n" for p in ("x", "y", "z", "nx", "ny", "nz"))
               + f"element face {len(I) // 3}\nproperty list uchar uint vertex_indices\nend_header\n")
        with open(fn, "wb") as f:
            f.write(hdr.encode())
            f.write(np.concatenate([np.array(P), np.array(N)], axis=1).astype("<f4").tobytes())
            faces = np.zeros(len(I) // 3, dtype=[("n", "u1"), ("i", "<u4", 3)])
            faces["n"] = 3
            faces["i"] = np.array(I).reshape(-1, 3)
            f.write(faces.tobytes())
        if m["kind"] == "diffuse":
            bsdf = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": list(m["rgb"])}}}
        elif m["kind"] == "emitter":
            bsdf = {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0, 0, 0]}}}
        else:
            # glTF's metal with base colour 1: GGX, alpha = roughness², Schlick F0 = 1 (F = 1).
            bsdf = {"type": "twosided", "bsdf": {"type": "roughconductor", "material": "none", "distribution": "ggx",
                                                 "alpha": m["roughness"] ** 2, "sample_visible": True}}
        d[f"shape_{k:03d}"] = {"type": "ply", "filename": fn, "face_normals": False, "bsdf": bsdf}
        if m["kind"] == "emitter":
            d[f"shape_{k:03d}"]["emitter"] = {"type": "area", "radiance": {"type": "rgb", "value": list(m["rgb"])}}
    for i, L in enumerate(s["point_lights"]):
        d[f"light_{i}"] = {"type": "point", "position": list(L["position"]),
                           "intensity": {"type": "rgb", "value": [c * L["intensity"] for c in L["color"]]}}
    for i, L in enumerate(s.get("directional_lights", [])):
        d[f"sun_{i}"] = {"type": "directional", "direction": list(L["direction"]),
                         "irradiance": {"type": "rgb", "value": [c * L["intensity"] for c in L["color"]]}}
    if "environment" in s:
        d["sky"] = {"type": "constant", "radiance": {"type": "rgb", "value": list(s["environment"])}}
    cam = s["camera"]
    M = np.array(look_at(cam["position"], cam["target"], cam["up"]), float).reshape(4, 4).T
    C = np.eye(4)
    C[:3, :3] = M[:3, :3] @ np.diag([-1.0, 1.0, -1.0])  # glTF looks down -Z; Mitsuba +Z, +X left
    C[:3, 3] = M[:3, 3]
    d["sensor"] = {"type": "perspective", "fov_axis": "y", "fov": cam["yfov_deg"], "near_clip": 0.001, "far_clip": 1e4,
                   "to_world": mi.ScalarTransform4f(C.tolist()),
                   "sampler": {"type": "independent", "sample_count": spp_per_pass},
                   "film": {"type": "hdrfilm", "width": W, "height": H, "rfilter": {"type": "box"},
                            "pixel_format": "rgb", "component_format": "float32"}}
    return d


def relmse(x, r):
    import numpy as np
    x = np.where(np.isfinite(x), x, 0.0)
    return float(np.mean((x - r) ** 2 / (r ** 2 + 0.01)))


def load_exr(path):
    import mitsuba as mi
    import numpy as np
    return np.array(mi.Bitmap(path), dtype=np.float64)[..., :3]


def save_exr(path, img):
    import mitsuba as mi
    import numpy as np
    mi.Bitmap(img.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(path)


def mitsuba_render(scene, seed0, spp=None, seconds=None):
    """Mean image of `spp` samples a pixel (chunks of 32), or of as many
    as `seconds` of wall time allow; with the spp and the time taken."""
    import mitsuba as mi
    import numpy as np
    t0 = time.time()
    acc, n, k, chunk = None, 0, 0, (32 if spp else 1)
    while True:
        c = min(chunk, spp - n) if spp else chunk
        t1 = time.time()
        img = np.array(mi.render(scene, spp=c, seed=seed0 + k), dtype=np.float64)[..., :3]
        dt = time.time() - t1
        acc = img * c if acc is None else acc + img * c
        n += c
        k += 1
        if spp and n >= spp:
            break
        if seconds is not None:
            left = seconds - (time.time() - t0)
            if left <= 0:
                break
            chunk = max(1, min(chunk * 2, int(left / max(dt / c, 1e-6))))
    return acc / n, n, time.time() - t0


def reference(d, s, spp):
    import mitsuba as mi
    import numpy as np
    mi.set_variant("llvm_ad_rgb")
    name = s["name"]
    integrator = s.get("reference_integrator", "path")
    with tempfile.TemporaryDirectory() as work:
        scene = mi.load_dict(mitsuba_dict(s, work, integrator))
        a, na, ta = mitsuba_render(scene, 1, spp=spp // 2)
        b, nb, tb = mitsuba_render(scene, 1000001, spp=spp // 2)
    ref = (a + b) / 2
    for suffix, img in (("ref-a", a), ("ref-b", b), ("ref", ref)):
        save_exr(os.path.join(d, f"{name}.{suffix}.exr"), img)
    half = float(np.mean((a - b) ** 2 / (ref ** 2 + 0.01)))
    side = os.path.join(d, f"{name}.json")
    meta = json.load(open(side))
    meta["reference"] = {
        "renderer": f"Mitsuba {mi.__version__} variant llvm_ad_rgb", "integrator": integrator, "max_depth": 64,
        "rr_depth": 16, "sampler": "independent", "reconstruction_filter": "box (1 pixel)", "spp": na + nb,
        "spp_meaning": "light paths per pixel" if integrator == "ptracer" else "camera paths per pixel",
        "halves": {"spp_each": na, "seeds_a_from": 1, "seeds_b_from": 1000001, "spp_per_pass": 32},
        "render_seconds": round(ta + tb, 1), "machine": "x86_64, 2 CPU cores (possibly shared; timings indicative)",
        "noise_floor": {"relmse_half_vs_half": half, "expected_relmse_of_reference": half / 4,
                        "relmse_definition": "mean over pixels and RGB channels of (x-ref)^2/(ref^2+0.01)"},
    }
    meta["image_mean_rgb"] = ref.reshape(-1, 3).mean(axis=0).tolist()
    json.dump(meta, open(side, "w"), indent=1)
    print(f"{name}: {na + nb} spp in {ta + tb:.0f} s; halves relMSE {half:.3e}, expected of the reference {half / 4:.3e}")


def race(d, s, seconds, binary, method, extra):
    import mitsuba as mi
    name = s["name"]
    gltf = os.path.join(d, f"{name}.gltf")
    ref = load_exr(os.path.join(d, f"{name}.ref.exr"))
    floor = json.load(open(os.path.join(d, f"{name}.json")))["reference"]["noise_floor"]["expected_relmse_of_reference"]
    with tempfile.TemporaryDirectory() as td:
        out = os.path.join(td, "ours.exr")
        cmd = [binary, "render", gltf, "--method", method, "--time", str(seconds), "--threads", "2", "-o", out, *extra]
        t0 = time.time()
        p = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.time() - t0
        if p.returncode != 0:
            sys.exit(f"photonmap failed: {' '.join(cmd)}\n{p.stderr[-2000:]}")
        ours = relmse(load_exr(out), ref)
        mi.set_variant("llvm_ad_rgb")
        scene = mi.load_dict(mitsuba_dict(s, td))
        mitsuba_render(scene, 0, spp=1)  # JIT warm-up, excluded
        img, spp, peer_wall = mitsuba_render(scene, 1, seconds=wall)
    peer = relmse(img, ref)
    print(f"scene: {name}  budget: {seconds}s  reference floor: {floor:.3g}")
    print(f"photonmap {method}: wall {wall:.1f}s relmse {ours:.5g} excess {ours - floor:.5g}")
    print(f"mitsuba path: wall {peer_wall:.1f}s spp {spp} relmse {peer:.5g} excess {peer - floor:.5g}")
    print(f"excess ratio: {(ours - floor) / max(peer - floor, 1e-12):.3f}")
    print(f"ratio: {ours / max(peer, 1e-12):.3f}")


def main(argv):
    if len(argv) >= 2 and argv[0] == "write":
        for n in argv[2:] or SCENES:
            write(argv[1], SCENES[n]())
    elif len(argv) == 4 and argv[0] == "reference":
        reference(argv[1], SCENES[argv[2]](), int(argv[3]))
    elif len(argv) >= 4 and argv[0] == "race":
        rest, extra = (argv[4:], [])
        if "--" in rest:
            k = rest.index("--")
            rest, extra = rest[:k], rest[k + 1:]
        opts = dict(zip(rest[::2], rest[1::2]))
        binary = opts.get("--bin", os.path.join(os.getcwd(), "target", "release", "photonmap"))
        race(argv[1], SCENES[argv[2]](), float(argv[3]), binary, opts.get("--method", "ptc"), extra)
    else:
        sys.exit(__doc__)


if __name__ == "__main__":
    main(sys.argv[1:])
