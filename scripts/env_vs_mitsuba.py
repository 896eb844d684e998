#!/usr/bin/env python3
"""Environment light against Mitsuba 3: a glass sphere on a diffuse plane
under a non-uniform environment map this script writes itself (a sky
gradient and a small bright sun, so the sphere casts a caustic).

  .peer-venv/bin/python scripts/env_vs_mitsuba.py [--spp 512] [--method ptc]
        [--bin target/release/photonmap] [--keep DIR]

Mitsuba renders the scene (peer.py's converter plus an `envmap` emitter)
twice with different seeds; photonmap renders it twice with `--env`. The
two Mitsuba renders measure Mitsuba's own noise; what photonmap adds on top
of both noises is its disagreement with Mitsuba. Prints the image means,
the relMSE of each pair, the excess and the caustic's brightness (the
plane under the sphere against the plane beside it) in both renderers.
Needs ../shared/tools/setup-peer.sh (Mitsuba 3, LLVM 19).
"""
import argparse, json, os, struct, subprocess, sys, tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, '..', '..', 'shared', 'tools'))
import numpy as np
import peer  # noqa: E402  (../shared/tools/peer.py: the kit scene converter)

W, H = 160, 120


def uv_sphere(center, r, n_lat=32, n_lon=64):
    P, N, I = [], [], []
    for i in range(n_lat + 1):
        th = np.pi * i / n_lat
        for j in range(n_lon + 1):
            ph = 2 * np.pi * j / n_lon
            n = np.array([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)])
            P.append(center + r * n)
            N.append(n)
    for i in range(n_lat):
        for j in range(n_lon):
            a, b = i * (n_lon + 1) + j, (i + 1) * (n_lon + 1) + j
            I += [[a, a + 1, b], [a + 1, b + 1, b]]
    return np.array(P), np.array(N), np.array(I)


def write_scene(work):
    """The kit-style glTF: a plane (diffuse 0.7) and a glass sphere."""
    s = 2.5
    plane = (np.array([[-s, 0, -s], [s, 0, -s], [s, 0, s], [-s, 0, s]], float),
             np.tile([0.0, 1.0, 0.0], (4, 1)), np.array([[0, 2, 1], [0, 3, 2]]))
    sphere = uv_sphere(np.array([0.0, 0.5, 0.0]), 0.5)
    blob, views, accessors, meshes = b'', [], [], []
    for mat, (P, N, I) in enumerate([plane, sphere]):
        prim = {}
        for key, arr, kind, comp in [('POSITION', P, 'VEC3', 5126), ('NORMAL', N, 'VEC3', 5126),
                                     ('indices', I.reshape(-1), 'SCALAR', 5125)]:
            data = arr.astype('<f4' if comp == 5126 else '<u4').tobytes()
            views.append({'buffer': 0, 'byteOffset': len(blob), 'byteLength': len(data)})
            acc = {'bufferView': len(views) - 1, 'componentType': comp,
                   'count': len(arr) if kind != 'SCALAR' else arr.size, 'type': kind}
            if key == 'POSITION':
                acc['min'], acc['max'] = P.min(0).tolist(), P.max(0).tolist()
            accessors.append(acc)
            blob += data
            if key == 'indices':
                prim['indices'] = len(accessors) - 1
            else:
                prim.setdefault('attributes', {})[key] = len(accessors) - 1
        prim['material'] = mat
        meshes.append({'primitives': [prim]})
    cam = np.eye(4)
    eye, target = np.array([0.0, 1.4, 3.0]), np.array([0.0, 0.35, 0.0])
    f = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(f, [0, 1, 0]); x /= np.linalg.norm(x)
    y = np.cross(x, f)
    cam[:3, 0], cam[:3, 1], cam[:3, 2], cam[:3, 3] = x, y, -f, eye
    g = {
        'asset': {'version': '2.0'},
        'extensionsUsed': ['KHR_materials_transmission', 'KHR_materials_ior', 'KHR_materials_specular'],
        'scene': 0,
        'scenes': [{'nodes': [0, 1, 2], 'extras': {'image_width': W, 'image_height': H}}],
        'nodes': [{'mesh': 0}, {'mesh': 1}, {'camera': 0, 'matrix': cam.T.reshape(-1).tolist()}],
        'cameras': [{'type': 'perspective', 'perspective': {'yfov': np.radians(40.0), 'aspectRatio': W / H,
                                                             'znear': 0.01}}],
        'meshes': meshes,
        'materials': [
            # specularFactor 0: a pure Lambertian, like the kit's diffuse
            # (without it glTF's default dielectric layer reflects at grazing
            # angles, and Mitsuba's converter would still make it Lambertian).
            {'pbrMetallicRoughness': {'baseColorFactor': [0.7, 0.7, 0.7, 1.0], 'metallicFactor': 0.0},
             'extensions': {'KHR_materials_specular': {'specularFactor': 0.0}},
             'doubleSided': True, 'extras': {'kit_material_kind': 'diffuse'}},
            {'pbrMetallicRoughness': {'baseColorFactor': [1, 1, 1, 1], 'metallicFactor': 0.0, 'roughnessFactor': 0.0},
             'extensions': {'KHR_materials_transmission': {'transmissionFactor': 1.0},
                            'KHR_materials_ior': {'ior': 1.5}},
             'extras': {'kit_material_kind': 'glass'}},
        ],
        'buffers': [{'uri': 'scene.bin', 'byteLength': len(blob)}],
        'bufferViews': views,
        'accessors': accessors,
    }
    open(os.path.join(work, 'scene.bin'), 'wb').write(blob)
    path = os.path.join(work, 'scene.gltf')
    json.dump(g, open(path, 'w'))
    return path


def write_environment(work):
    """An equirectangular map in Mitsuba's convention (row 0 up): a blue
    gradient sky, a darker ground and a sun 50° up towards +X/−Z."""
    w, h = 256, 128
    v, u = np.meshgrid((np.arange(h) + 0.5) / h, (np.arange(w) + 0.5) / w, indexing='ij')
    th, ph = np.pi * v, 2 * np.pi * u
    d = np.stack([np.sin(th) * np.sin(ph), np.cos(th), -np.sin(th) * np.cos(ph)], -1)
    sky = np.where(d[..., 1:2] > 0, [0.4, 0.6, 1.0] * (0.5 + 0.5 * d[..., 1:2]), [0.25, 0.2, 0.15])
    sun_dir = np.array([np.cos(np.radians(50)) * np.sin(np.radians(60)), np.sin(np.radians(50)),
                        -np.cos(np.radians(50)) * np.cos(np.radians(60))])
    # About 3 texels wide, so both renderers resolve it alike.
    sun = 60.0 * np.exp(-(1 - d @ sun_dir) / 2e-3)[..., None] * np.array([1.0, 0.9, 0.7])
    img = (sky + sun).astype(np.float32)
    import mitsuba as mi
    path = os.path.join(work, 'env.exr')
    mi.Bitmap(img, mi.Bitmap.PixelFormat.RGB).write(path)
    return path


def mitsuba_render(gltf, env, work, spp, seed):
    import mitsuba as mi
    mi.set_variant('llvm_ad_rgb')
    d = peer.mitsuba_scene(gltf, work, 'path')
    d['environment'] = {'type': 'envmap', 'filename': env}
    scene = mi.load_dict(d)
    acc, n, k = None, 0, 0
    while n < spp:
        c = min(64, spp - n)
        img = np.array(mi.render(scene, spp=c, seed=seed * 1000 + k), dtype=np.float64)
        acc = img * c if acc is None else acc + img * c
        n += c
        k += 1
    return acc / n


def ours_render(binary, gltf, env, work, spp, seed, method):
    out = os.path.join(work, f'ours-{seed}.exr')
    cmd = [binary, 'render', gltf, '--env', env, '--method', method, '--seed', str(seed), '-o', out]
    cmd += ['--spp', str(spp)] if method == 'pt' else ['--passes', str(spp)]
    p = subprocess.run(cmd, capture_output=True, text=True)
    if p.returncode != 0:
        sys.exit(f'photonmap failed: {" ".join(cmd)}\n{p.stderr[-2000:]}')
    return peer.load_exr(out)


def caustic_contrast(img, gltf):
    """Mean luminance of the sun's caustic (the focused spot inside the
    sphere's shadow, towards the camera and left of the sphere: the sun is
    behind it on the right) over that of the open plane near the camera.
    Windows in image space, placed from Mitsuba's render at 160×120."""
    lum = img @ np.array([0.2126, 0.7152, 0.0722])
    spot = lum[int(0.63 * H):int(0.70 * H), int(0.36 * W):int(0.44 * W)]
    plane = lum[int(0.84 * H):int(0.96 * H), :int(0.12 * W)]
    return float(spot.mean() / max(plane.mean(), 1e-9))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument('--spp', type=int, default=512)
    ap.add_argument('--method', default='ptc')
    ap.add_argument('--bin', default=os.path.join(os.getcwd(), 'target', 'release', 'photonmap'))
    ap.add_argument('--keep', help='write the scene, the map and the renders here')
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        work = a.keep or tmp
        os.makedirs(work, exist_ok=True)
        gltf, env = write_scene(work), write_environment(work)
        m1, m2 = (mitsuba_render(gltf, env, work, a.spp, s) for s in (1, 2))
        o1, o2 = (ours_render(a.bin, gltf, env, work, a.spp, s, a.method) for s in (1, 2))
        mitsuba, ours = (m1 + m2) / 2, (o1 + o2) / 2
        noise_m, noise_o = peer.relmse(m1, m2) / 4, peer.relmse(o1, o2) / 4   # of each mean
        between = peer.relmse(ours, mitsuba)
        print(f'means: mitsuba {mitsuba.reshape(-1, 3).mean(0).round(5)}  ours {ours.reshape(-1, 3).mean(0).round(5)}')
        print(f'relMSE mitsuba seed 1 vs 2: {peer.relmse(m1, m2):.4g}, ours seed 1 vs 2: {peer.relmse(o1, o2):.4g}')
        print(f'relMSE ours vs mitsuba (means of 2): {between:.4g}; expected from noise alone {noise_m + noise_o:.4g}')
        print(f'excess (disagreement beyond noise): {between - noise_m - noise_o:.4g}')
        print(f'caustic contrast (the spot / the open plane): mitsuba {caustic_contrast(mitsuba, gltf):.3f}  '
              f'ours {caustic_contrast(ours, gltf):.3f}')
        if a.keep:
            import mitsuba as mi
            mi.Bitmap(mitsuba.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(os.path.join(work, 'mitsuba.exr'))
            mi.Bitmap(ours.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(os.path.join(work, 'ours.exr'))


if __name__ == '__main__':
    main()
