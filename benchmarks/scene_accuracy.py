"""Accuracy of ``measure`` on generated bench scenes (:mod:`reposekit.synth_scenes`) and side
views (:mod:`reposekit.synth`, ``--kind side``).

Prints one JSON object: for each set of seeds, how many scenes were measured, the flank
errors (mean and worst of |measured - truth|, deg), the worst antisymmetric part
(left error - right error) / 2, the same three against the outline as drawn
(``against_drawn_outline``: ``truth["left_outline_deg"]``, the straight line through the
heap's drawn edge, its grains included, over the fitted heights; it departs from the cone's
tangent lines by 0.13 deg rms), the worst error of the camera roll, the flanks more than
1 and 2 deg off with ``ok: true``, how honest the standard errors are (the rms of error
over standard error, ``error_over_se_rms``, and the share of flanks within two standard
errors, ``within_2se_share``: 1 and 0.95 for honest ones), the scenes measured by one flank
the other refused (``one_flank_refused``), and each refusal's reason; the time taken and the
versions. The truths are geometric (the tangent lines of the projected cone; the drawn
lines of a side view), so these are the figures quoted in ``docs/measurement.md`` for issues
16 and 19.

Usage::

    python benchmarks/scene_accuracy.py                       # the two test sets
    python benchmarks/scene_accuracy.py --kind bench --seeds 1100-1159,3100-3159
    python benchmarks/scene_accuracy.py --kind shadow --seeds 0-59 --noise 1.0
    python benchmarks/scene_accuracy.py --kind bench --seeds 100-159 --lift-gates
    python benchmarks/scene_accuracy.py --kind bench --box alternate --flanks named
    python benchmarks/scene_accuracy.py --kind side             # side views 5000-5399,6000-6399
    python benchmarks/scene_accuracy.py --kind bench --loose 60  # seeds strewn around each heap
    python benchmarks/scene_accuracy.py --kind bench --yaw 4     # the camera turned by 4 deg
    python benchmarks/scene_accuracy.py --kind bench --tube alternate  # the cylinder beside

``--noise`` and ``--jpeg-quality`` (0: no JPEG) override what each scene drew, ``--loose n``
strews n seeds on the table around each heap, ``--tiles f`` puts a tiled wall behind it
(tiles ``f`` of the width across), ``--tube`` stands the lifted cylinder beside it
(on the side named, or alternately), ``--yaw deg`` turns the camera about the
vertical (:func:`reposekit.synth_scenes.turn_camera`: the table's edges converge; the truths
are mapped with the picture); ``--perturb`` measures each picture changed as another
camera, framing or light would (``_perturbations``: its gray version, BT.601 luma, as a
monochrome camera gives; cropped; resized; a gamma curve; darker; a lens's fall-off to the
corners; a lamp's pool of light, 15 % brighter at the middle (``lamp``) or 20 % off to the
right (``lamp-side``); a window's light from the left, overexposing the wall beside it; a warm
white balance clipping the red alone (``warm``: red x1.25, blue x0.9); the camera turned by 4
deg about its axis), against the same truths; ``--ideal``
draws each scene's heap, grains and camera as drawn but black seeds on a white table before a
light wall, with no shadow, lighting gradient, blur, noise or JPEG: what is left of the errors
is the outline's own (its grains, the footprint's curve at the toes), the floor any reading
of the outline meets;
``--lift-gates`` lifts the scene gates (rms, standard error, weak step, half fitted) to show
what the refused scenes would have given. ``--box`` stands a box's wall at each heap's top
(``scene_photo(box=...)``); ``--flanks named`` then asks for the one flank by name, and
``spurious_flank`` lists any flank measured where the box stands (or, in a side view, where
the wall stands). ``--kind side`` draws ``synth.random_params(seed, megapixels=(0.5, 0.9))``,
a slope against a wall for seeds 3 mod 4, with ``--noise`` and ``--jpeg-quality`` as
overrides.
"""

from __future__ import annotations

import argparse
import json
import time
from contextlib import nullcontext
from multiprocessing import Pool

import numpy as np

LIFTED = {"max_scene_rel_rms": 1.0, "max_scene_se_deg": 99.0, "max_scene_weak_edge": 1.0,
          "min_scene_half_fitted": 0.0, "min_scene_upper_fitted": 0.0,
          "max_scene_bend_deg": 90.0, "max_scene_lone_se_deg": 99.0,
          "max_scene_texture_only": 1.0}


#: ``--ideal``: the scene's geometry in the contrast and cleanness no photo has.
IDEAL = {"table": "white plastic", "wall_tone": 210.0, "seeds": "rape", "seed_gain": 1.0,
         "light_gradient": 0.0, "shadow": False, "noise": 0.0, "blur": 0.0,
         "jpeg_quality": None}


def _seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        a, _, b = part.strip().partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def _rotated(img, deg: float = 4.0):
    """``img`` turned by ``deg`` anticlockwise about its centre, its edges cropped by 8 % (no
    corner left empty)."""
    import cv2

    h, w = img.shape[:2]
    turn = cv2.getRotationMatrix2D((w / 2, h / 2), deg, 1.0)
    img = cv2.warpAffine(img, turn, (w, h), flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REFLECT)
    return img[int(0.08 * h):h - int(0.08 * h), int(0.08 * w):w - int(0.08 * w)]


def _vignetted(img, falloff: float = 0.3):
    """``img`` darkened towards its corners by ``falloff`` (half of it mid-side), as by a lens."""
    h, w = img.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = 0.5 * ((xx - w / 2) / (w / 2)) ** 2 + 0.5 * ((yy - h / 2) / (h / 2)) ** 2
    return np.clip(img * (1 - falloff * r2)[..., None], 0, 255).astype(np.uint8)


def _lit(img, cx: float, cy: float, depth: float, radius: float = 0.6):
    """``img`` under a lamp's pool of light centred at (``cx``, ``cy``) (fractions of the
    width and height): brightness ``1 - depth`` far from it, 1 at its centre, falling off
    as a Gaussian of ``radius`` (a fraction of each side)."""
    h, w = img.shape[:2]
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    r2 = ((xx - cx * w) / (radius * w)) ** 2 + ((yy - cy * h) / (radius * h)) ** 2
    return np.clip(img * ((1 - depth) + depth * np.exp(-r2))[..., None], 0, 255
                   ).astype(np.uint8)


def _window_lit(img, near: float = 1.3, far: float = 0.75):
    """``img`` lit from a window on its left: brightness ``near`` at the left edge to
    ``far`` at the right, the wall beside the window overexposed (clipped at 255)."""
    ramp = np.linspace(near, far, img.shape[1], dtype=np.float32)[None, :, None]
    return np.clip(img * ramp, 0, 255).astype(np.uint8)


def _warm(img, red: float = 1.25, blue: float = 0.9):
    """``img`` (BGR) under a warm white balance: red raised, clipping where it passes white
    (a channel clipped alone, where ``window`` clips all three)."""
    out = img.astype(np.float32) * np.array([blue, 1.0, red], np.float32)
    return np.clip(out, 0, 255).astype(np.uint8)


def _perturbations():
    """``--perturb``: what each picture (BGR) is changed by. The camera's roll changes by the
    turn ("rotate": -4 deg), nothing else of the truth."""
    import cv2

    return {
        "gray": lambda im: cv2.cvtColor(im, cv2.COLOR_BGR2GRAY),
        "crop": lambda im: im[int(0.02 * im.shape[0]):, int(0.04 * im.shape[1]):],
        "down": lambda im: cv2.resize(im, None, fx=0.7, fy=0.7, interpolation=cv2.INTER_AREA),
        "up": lambda im: cv2.resize(im, None, fx=1.6, fy=1.6, interpolation=cv2.INTER_CUBIC),
        "gamma": lambda im: (255 * (im / 255.0) ** 1.6).astype(np.uint8),
        "dark": lambda im: (im * 0.6).astype(np.uint8),
        "vignette": _vignetted,
        "lamp": lambda im: _lit(im, 0.45, 0.4, 0.15),
        "lamp-side": lambda im: _lit(im, 0.75, 0.5, 0.2, 0.5),
        "window": _window_lit,
        "warm": _warm,
        "rotate": _rotated,
    }


def side_view(seed: int, override: dict):
    """The ``--kind side`` picture of ``seed``: a :func:`reposekit.synth.synth_heap` side
    view, a single slope against a wall for one seed in four, 0.5-0.9 megapixels."""
    from reposekit.synth import random_params, synth_heap

    kind = "wall" if seed % 4 == 3 else "cone"
    return synth_heap(**{**random_params(seed, megapixels=(0.5, 0.9), kind=kind), **override})


def _one(job) -> dict:
    from reposekit.imaging import measure
    from reposekit.synth_scenes import random_scene, scene_photo, turn_camera

    kind, seed, override, limits, box, flanks, perturb, yaw = job
    if kind == "side":
        sc = side_view(seed, override)
    else:
        if box == "alternate":
            box = "right" if seed % 2 == 0 else "left"
        tube = override.get("tube")
        if tube == "alternate":
            tube = "left" if seed % 2 == 0 else "right"
        sc = scene_photo(**{**random_scene(seed, kind), **override, "box": box, "tube": tube})
        if yaw:
            sc = turn_camera(sc, yaw)
    if flanks == "named":
        flanks = "auto" if box is None else ("left" if box == "right" else "right")
    img = sc.image
    if perturb:
        img = _perturbations()[perturb](img)
    img = np.ascontiguousarray(img[:, :, ::-1] if img.ndim == 3 else img)
    m = measure(img, limits=limits, flanks=flanks)
    t = sc.truth
    if not m.ok:
        return {"seed": seed, "ok": False, "reason": m.error}
    roll = t["roll_deg"] - (4.0 if perturb == "rotate" else 0.0)
    out = {"seed": seed, "ok": True, "roll_err": m.roll_deg - roll, "spurious": [],
           "lone": bool(m.refused_flanks)}
    for side in ("left", "right"):
        got = getattr(m, f"{side}_deg")
        out[f"{side}_err"] = None if got is None or t[f"{side}_deg"] is None else (
            got - t[f"{side}_deg"])
        out[f"{side}_se"] = getattr(m, f"{side}_se_deg")
        drawn = t.get(f"{side}_outline_deg")
        out[f"{side}_outline_err"] = None if got is None or drawn is None else got - drawn
        if got is not None and t[f"{side}_deg"] is None:
            out["spurious"].append(side)   # a flank where the box or wall stands
    return out


def _errors(ok: list[dict], key: str) -> dict:
    """Flank errors ``{side}_{key}`` of the scenes ``ok``: mean and worst of their sizes, and
    the worst antisymmetric part (left - right) / 2 where both flanks were measured."""
    pairs = [(r, [abs(r[f"{s}_{key}"]) for s in ("left", "right")
                  if r.get(f"{s}_{key}") is not None]) for r in ok]
    pairs = [(r, e) for r, e in pairs if e]
    worst = np.array([max(e) for _, e in pairs])
    out = {"flank_error_mean_deg": float(np.mean([v for _, e in pairs for v in e])),
           "flank_error_worst_deg": float(worst.max()),
           "worst_seed": pairs[int(worst.argmax())][0]["seed"]}
    two = [r for r in ok if r.get(f"left_{key}") is not None
           and r.get(f"right_{key}") is not None]
    if two:
        anti = np.array([abs(r[f"left_{key}"] - r[f"right_{key}"]) / 2 for r in two])
        out.update(antisymmetric_worst_deg=float(anti.max()),
                   antisymmetric_seed=two[int(anti.argmax())]["seed"])
    return out


def summarize(rows: list[dict]) -> dict:
    """Figures of one set of per-scene results (see the module notes).

    Every flank measured counts (one of a slope against a box's wall too); the
    antisymmetric part only where both were measured.
    """
    ok = [r for r in rows if r["ok"] and (r["left_err"] is not None
                                          or r["right_err"] is not None)]
    out = {"scenes": len(rows), "measured": sum(r["ok"] for r in rows)}
    out["measured_share"] = out["measured"] / max(len(rows), 1)
    if ok:
        out.update(_errors(ok, "err"))
        worst = np.array([max(abs(e) for e in (r["left_err"], r["right_err"]) if e is not None)
                          for r in ok])
        out.update(
            roll_error_worst_deg=float(max(abs(r["roll_err"]) for r in ok)),
            over_1deg=[[r["seed"], round(float(w), 3)] for r, w in zip(ok, worst, strict=True)
                       if w > 1.0],
            over_2deg=[[r["seed"], round(float(w), 3)] for r, w in zip(ok, worst, strict=True)
                       if w > 2.0])
        z = np.array([r[f"{side}_err"] / r[f"{side}_se"] for r in ok for side in ("left", "right")
                      if r[f"{side}_err"] is not None and r.get(f"{side}_se")])
        if z.size:
            # How honest the standard errors are: 1 and 95 % where they are.
            out.update(error_over_se_rms=float(np.sqrt(np.mean(z * z))),
                       within_2se_share=float(np.mean(np.abs(z) <= 2.0)))
        drawn = [r for r in ok if r.get("left_outline_err") is not None
                 or r.get("right_outline_err") is not None]
        if drawn:
            out["against_drawn_outline"] = _errors(drawn, "outline_err")
    out["spurious_flank"] = [[r["seed"], side] for r in rows if r["ok"]
                             for side in r.get("spurious", [])]
    out["one_flank_refused"] = [r["seed"] for r in rows if r["ok"] and r.get("lone")]
    out["refused"] = [[r["seed"], r["reason"]] for r in rows if not r["ok"]]
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--kind", choices=["shadow", "bench", "both", "side"], default="both",
                   help="side: reposekit.synth side views instead of bench scenes")
    p.add_argument("--seeds", default=None,
                   help="ranges such as 0-59,1000-1059 (default: each kind's test set)")
    p.add_argument("--noise", type=float, default=None)
    p.add_argument("--jpeg-quality", type=int, default=None)
    p.add_argument("--lift-gates", action="store_true")
    p.add_argument("--ideal", action="store_true",
                   help="the same heaps in ideal contrast, no noise (the outline's own errors)")
    p.add_argument("--box", choices=["left", "right", "alternate"], default=None,
                   help="a box's wall at the heap's top on that side (alternate: by seed)")
    p.add_argument("--flanks", choices=["auto", "named"], default="auto",
                   help="named: ask for the flank away from the box by name")
    p.add_argument("--perturb", choices=list(_perturbations()), default=None,
                   help="measure each picture changed so (gray: a monochrome camera's)")
    p.add_argument("--loose", type=int, default=None,
                   help="strew this many loose seeds on the table around each heap")
    p.add_argument("--tube", choices=["left", "right", "alternate"], default=None,
                   help="the lifted cylinder standing on the table beside each heap")
    p.add_argument("--yaw", type=float, default=0.0,
                   help="the camera turned this many deg about the vertical (the table's "
                        "edges converge; synth_scenes.turn_camera)")
    p.add_argument("--tiles", type=float, default=None,
                   help="a tiled wall behind each heap, tiles this share of the width across")
    p.add_argument("--jobs", type=int, default=2)
    args = p.parse_args(argv)
    bench_only = [name for name, given in (
        ("--ideal", args.ideal), ("--box", args.box), ("--loose", args.loose is not None),
        ("--tube", args.tube), ("--yaw", args.yaw), ("--tiles", args.tiles)) if given]
    if args.kind == "side" and bench_only:
        p.error(f"{', '.join(bench_only)}: options of bench scenes, not for --kind side")

    import cv2

    import reposekit

    override = {}
    if args.noise is not None:
        override["noise"] = args.noise
    if args.jpeg_quality is not None:
        override["jpeg_quality"] = args.jpeg_quality or None
    if args.tube:
        override["tube"] = args.tube
    if args.loose is not None:
        override["loose_seeds"] = args.loose
    if args.tiles:
        override.update(wall="tiles", tile_frac=args.tiles)
    if args.ideal:
        override.update(IDEAL)
    limits = LIFTED if args.lift_gates else None
    kinds = ["shadow", "bench"] if args.kind == "both" else [args.kind]
    test_sets = {"shadow": "0-59", "bench": "100-159", "side": "5000-5399,6000-6399"}
    t0 = time.perf_counter()
    sets = []
    with Pool(args.jobs) if args.jobs > 1 else nullcontext() as pool:
        for kind in kinds:
            spec = args.seeds or test_sets[kind]
            for part in spec.split(","):
                jobs = [(kind, s, override, limits, args.box, args.flanks, args.perturb,
                         args.yaw) for s in _seeds(part)]
                rows = pool.map(_one, jobs, chunksize=2) if pool else [_one(j) for j in jobs]
                sets.append({"kind": kind, "seeds": part.strip(), **summarize(rows)})
    print(json.dumps({
        "sets": sets, "override": override, "gates_lifted": bool(args.lift_gates),
        "box": args.box, "flanks": args.flanks, "perturb": args.perturb, "yaw_deg": args.yaw,
        "seconds": round(time.perf_counter() - t0, 1), "jobs": args.jobs,
        "versions": {"reposekit": reposekit.__version__, "numpy": np.__version__,
                     "opencv": cv2.__version__}}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
