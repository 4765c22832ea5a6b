#!/usr/bin/env python3
"""Renders a psurf scene with Mitsuba 3 (`volpath`) for a wall-time budget.

For side-by-side measurements only (docs/performance.md); not run by CI.
Mitsuba is installed outside the repository, for example:

    python3 -m venv /tmp/mtsvenv && /tmp/mtsvenv/bin/pip install mitsuba==3.9.1 numpy
    apt-get install libllvm19
    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so \
        /tmp/mtsvenv/bin/python benches/scripts/mitsuba_compare.py \
        cli/scenes/fog-room.json --paths all --max-bounces 8 --time 60 --out mts.exr

The scene is translated from psurf's JSON: quads as two-sided diffuse
rectangles, the medium's box as a null-BSDF cube around a homogeneous
medium (index-matched; 1e-4 larger, so that surfaces on its faces are
inside it), point and spot lights (the spot with a hard edge),
quad lights as one-sided area emitters on black rectangles, and the camera
with psurf's vertical field of view, a box filter and near_clip 1e-6 (the
default 0.01 cuts the first 1% of the fog in front of the camera).
`--paths medium` renders with black surfaces (psurf's `medium` class has
no surface vertices; an emitter seen directly is not in view in the
built-in scenes). `max_depth` is `--max-bounces` + 1 (Mitsuba counts the
segment to the emitter). The wall time counts from the scene's load to the
image written, the first batch's JIT compilation included; batches of
`--batch` samples per pixel run until the next would end past the budget.
Prints samples per pixel, seconds and samples per second.
"""

import argparse
import json
import os
import sys
import time

import drjit as dr
import mitsuba as mi


def rgb(v):
    return [float(v)] * 3 if isinstance(v, (int, float)) else [float(x) for x in v]


def rect(corner, eu, ev):
    c = [corner[i] + 0.5 * (eu[i] + ev[i]) for i in range(3)]
    n = [eu[1] * ev[2] - eu[2] * ev[1], eu[2] * ev[0] - eu[0] * ev[2], eu[0] * ev[1] - eu[1] * ev[0]]
    ln = sum(x * x for x in n) ** 0.5
    n = [x / ln for x in n]
    m = [
        [0.5 * eu[0], 0.5 * ev[0], n[0], c[0]],
        [0.5 * eu[1], 0.5 * ev[1], n[1], c[1]],
        [0.5 * eu[2], 0.5 * ev[2], n[2], c[2]],
        [0.0, 0.0, 0.0, 1.0],
    ]
    return mi.ScalarTransform4f(m)


def scene_dict(s, paths, max_bounces, spp):
    cam = s["camera"]
    w, h = cam["resolution"]
    d = {
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": max_bounces + 1},
    }
    sensor = {
        "type": "perspective",
        "fov": float(cam["fov_deg"]),
        "fov_axis": "y",
        "near_clip": 1e-6,
        "far_clip": 1e7,
        "to_world": mi.ScalarTransform4f().look_at(
            origin=cam["position"], target=cam["look_at"], up=cam["up"]
        ),
        "film": {
            "type": "hdrfilm",
            "width": w,
            "height": h,
            "rfilter": {"type": "box"},
            "pixel_format": "rgb",
        },
        "sampler": {"type": "independent", "sample_count": spp},
    }
    black = paths == "medium"
    med = s.get("medium")
    if med:
        ss, sa = rgb(med["sigma_s"]), rgb(med["sigma_a"])
        st = [a + b for a, b in zip(ss, sa)]
        ph = med.get("phase", {"type": "isotropic"})
        phase = {"type": "isotropic"} if ph["type"] == "isotropic" else {"type": "hg", "g": float(ph["g"])}
        medium = {
            "type": "homogeneous",
            "sigma_t": {"type": "rgb", "value": st},
            "albedo": {"type": "rgb", "value": [a / t if t > 0 else 0.0 for a, t in zip(ss, st)]},
            "phase": phase,
        }
        d["fog"] = medium
        b = med.get("bounds")
        if b:
            lo, hi = b["min"], b["max"]
            c = [(lo[i] + hi[i]) / 2 for i in range(3)]
            # 1e-4 larger than the box: surfaces on its faces (a room's
            # walls, a floor) then lie inside the medium, and the cube's
            # faces do not fight them for the same hit distance.
            e = [(hi[i] - lo[i]) / 2 * (1 + 1e-4) for i in range(3)]
            d["fog_box"] = {
                "type": "cube",
                "to_world": mi.ScalarTransform4f().translate(c).scale(e),
                "bsdf": {"type": "null"},
                "interior": {"type": "ref", "id": "fog"},
            }
            p = cam["position"]
            if all(lo[i] < p[i] < hi[i] for i in range(3)):
                sensor["medium"] = {"type": "ref", "id": "fog"}
        else:
            sensor["medium"] = {"type": "ref", "id": "fog"}
    d["sensor"] = sensor
    for i, surf in enumerate(s.get("surfaces", [])):
        if surf["type"] != "quad":
            sys.exit(f"surface {i}: only quads are translated, found {surf['type']}")
        refl = [0.0] * 3 if black else rgb(surf.get("albedo", 0.5))
        d[f"surface_{i}"] = {
            "type": "rectangle",
            "to_world": rect(surf["corner"], surf["edge_u"], surf["edge_v"]),
            "bsdf": {"type": "twosided", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": refl}}},
        }
    for i, l in enumerate(s["lights"]):
        t = l["type"]
        if t == "point":
            d[f"light_{i}"] = {
                "type": "point",
                "position": l["position"],
                "intensity": {"type": "rgb", "value": rgb(l["intensity"])},
            }
        elif t == "spot":
            pos, dirn = l["position"], l["direction"]
            tgt = [pos[k] + dirn[k] for k in range(3)]
            up = [0, 0, 1] if abs(dirn[1]) > 0.9 else [0, 1, 0]
            cone = float(l["cone_deg"])
            d[f"light_{i}"] = {
                "type": "spot",
                "to_world": mi.ScalarTransform4f().look_at(origin=pos, target=tgt, up=up),
                "intensity": {"type": "rgb", "value": rgb(l["intensity"])},
                "cutoff_angle": cone,
                "beam_width": cone * (1 - 1e-6),
            }
        elif t == "quad":
            d[f"light_{i}"] = {
                "type": "rectangle",
                "to_world": rect(l["corner"], l["edge_u"], l["edge_v"]),
                "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0] * 3}},
                "emitter": {"type": "area", "radiance": {"type": "rgb", "value": rgb(l["radiance"])}},
            }
        else:
            sys.exit(f"light {i}: only point, spot and quad lights are translated, found {t}")
    return d


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--paths", choices=["all", "medium"], default="all")
    ap.add_argument("--max-bounces", type=int, default=8)
    ap.add_argument("--time", type=float, default=60.0)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    start = time.time()
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(a.threads)
    with open(a.scene) as f:
        s = json.load(f)
    scene = mi.load_dict(scene_dict(s, a.paths, a.max_bounces, a.batch))
    acc, n, slowest = None, 0, 0.0
    while True:
        t0 = time.time()
        img = mi.render(scene, spp=a.batch, seed=a.seed * 100003 + n)
        dr.eval(img)
        arr = mi.TensorXf(img)
        acc = arr if acc is None else acc + arr
        n += 1
        dt = time.time() - t0
        if n > 1:
            slowest = max(slowest, dt)
        if time.time() + max(slowest, dt if n == 1 else 0.0) * 1.02 > start + a.time:
            break
    out = acc / n
    mi.Bitmap(out, pixel_format=mi.Bitmap.PixelFormat.RGB).write(a.out)
    wall = time.time() - start
    spp = n * a.batch
    print(f"mitsuba {mi.__version__} {a.paths}: {spp} spp in {wall:.2f} s ({spp / wall:.2f} spp/s), {a.threads} threads")


if __name__ == "__main__":
    os.environ.setdefault("DRJIT_LIBLLVM_PATH", "/usr/lib/x86_64-linux-gnu/libLLVM-19.so")
    main()
