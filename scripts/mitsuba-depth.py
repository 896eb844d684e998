"""Mitsuba's path tracer on a kit scene at several path-length caps: the
time of SPP samples per pixel at each `max_depth` (JIT warm-up excluded,
as `peer.py render` excludes it). Set against `photonmap render S --method
pt --spp SPP --max-bounces B` (B = max_depth - 1) it splits the time into
what a sample and what each vertex costs (docs/performance.md, "The path tracer").

    .peer-venv/bin/python scripts/mitsuba-depth.py tests/scenes/sds.gltf 64 2 3 5 64

Needs the peer venv (`../shared/tools/setup-peer.sh`, in .peer-venv).
"""
import os
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), '..', '..', 'shared', 'tools'))
import numpy as np  # noqa: E402
import peer  # noqa: E402


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    import mitsuba as mi
    mi.set_variant('llvm_ad_rgb')
    scene_path, spp = sys.argv[1], int(sys.argv[2])
    for depth in (int(d) for d in sys.argv[3:]):
        with tempfile.TemporaryDirectory() as work:
            scene = mi.load_dict(peer.mitsuba_scene(scene_path, work, 'path', max_depth=depth))
            np.array(mi.render(scene, spp=1, seed=0))
            t0, n, k = time.time(), 0, 1
            while n < spp:
                c = min(64, spp - n)
                np.array(mi.render(scene, spp=c, seed=k))
                n, k = n + c, k + 1
            print(f'mitsuba max_depth {depth}: {time.time() - t0:.2f} s', flush=True)


main()
