"""Photo-like heap images with known flank angles, for testing the measurement.

:func:`synth_heap` draws a side view of a heap of seeds on a table: straight flanks
at exactly the requested angles *relative to the base line* (the whole scene is
rolled with the camera), a rounded apex, seed-grain texture with single grains
standing proud of the surface, shading, a background gradient, a soft shadow, a
table edge, loose seeds beside the toes, sensor noise, optical blur and JPEG
compression. A single slope against a wall (what the pumping-plate method leaves)
is drawn with ``kind="wall"``. Every random choice comes from ``seed``.

The truth is exact by construction: grains are placed on the flank lines with an
offset distribution that is the same all along them, so the visible edge is the
flank line shifted parallel to itself, and noise, blur and compression do not
move edges on average. Any one heap's grains stand where chance put them, so its drawn
edge turns a little from the line; ``truth["left_outline_deg"]`` and
``["right_outline_deg"]`` are the drawn edge's own lines (:mod:`reposekit.synth_outline`),
the seeds standing proud left out.

``python -m reposekit.synth --out images`` regenerates the sample images of the
repository and their ``truth.csv``.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from .synth_outline import outline_tilt

__all__ = ["SynthHeap", "synth_heap", "random_params", "read_truth", "write_samples",
           "SAMPLES", "OUTLINE_WINDOW", "main"]


#: Heights of a flank (fractions from toe to apex) its drawn outline is fitted over, for
#: ``truth["left_outline_deg"]`` and ``["right_outline_deg"]``: the reading's window for a
#: heap whose toes are where its outline meets the base line (``FIT_RANGE["base line"]`` of
#: :mod:`reposekit.imaging.pipeline`).
OUTLINE_WINDOW = (0.2, 0.8)


@dataclass
class SynthHeap:
    """A generated image and its truth.

    Attributes
    ----------
    image : ndarray of uint8, shape (H, W, 3)
        BGR image as decoded from ``jpeg`` (artefacts included) or the raw render
        when ``jpeg_quality`` was None.
    jpeg : bytes or None
        The encoded file.
    truth : dict
        ``left_deg``, ``right_deg`` (None for a wall side), ``roll_deg``, ``kind``,
        ``height_px`` (corner height of the flank lines above the base),
        ``apex_px``, ``base_point_px`` and every drawing parameter.
    """

    image: np.ndarray
    jpeg: bytes | None
    truth: dict = field(default_factory=dict)

    def write(self, path) -> Path:
        """Write the image (JPEG bytes as they are, else PNG) atomically."""
        from reposekit.io import atomic_write_bytes

        path = Path(path)
        if self.jpeg is not None and path.suffix.lower() in (".jpg", ".jpeg"):
            data = self.jpeg
        else:
            ok, buf = cv2.imencode(path.suffix or ".png", self.image)
            if not ok:
                raise ValueError(f"{path}: OpenCV cannot encode this file type")
            data = buf.tobytes()
        return atomic_write_bytes(path, data)


def random_params(seed: int, *, megapixels: float | tuple[float, float] = (0.5, 2.0),
                  angle_range=(18.0, 40.0), max_roll_deg: float = 3.0,
                  kind: str | None = "cone", jpeg_range=(60, 95)) -> dict:
    """Draw the parameters of :func:`synth_heap` at random (reproducibly from ``seed``).

    Left and right angles differ by at least 1.5 degrees.
    """
    rng = np.random.default_rng(seed)
    mp = float(megapixels) if np.isscalar(megapixels) else float(rng.uniform(*megapixels))
    left = float(rng.uniform(*angle_range))
    right = float(rng.uniform(*angle_range))
    while abs(right - left) < 1.5:
        right = float(rng.uniform(*angle_range))
    kind = kind or ("wall" if rng.random() < 0.25 else "cone")
    return {
        "megapixels": mp, "aspect": float(rng.choice([4 / 3, 3 / 2, 16 / 9])),
        "left_deg": left, "right_deg": right,
        "roll_deg": float(rng.uniform(-max_roll_deg, max_roll_deg)),
        "kind": kind, "wall_side": str(rng.choice(["left", "right"])),
        "polarity": str(rng.choice(["dark", "light"])),
        "noise": float(rng.uniform(1.0, 6.0)), "blur": float(rng.uniform(0.3, 1.5)),
        "jpeg_quality": int(rng.integers(jpeg_range[0], jpeg_range[1] + 1)),
        "grain_frac": float(rng.uniform(0.006, 0.012)),
        "seed": int(seed),
    }


def _profile(u: np.ndarray, corner_u: float, corner_v: float, s1: float, s2: float,
             d1: float, d2: float) -> np.ndarray:
    """Height of two lines meeting at a corner, rounded by a quadratic Bezier fillet.

    Line 1 (slope ``s1``) left of the corner, line 2 (slope ``s2``) right of it; the
    fillet runs from ``corner_u - d1`` to ``corner_u + d2`` and is tangent to both.
    """
    v = np.minimum(corner_v + s1 * (u - corner_u), corner_v + s2 * (u - corner_u))
    ul, ur = corner_u - d1, corner_u + d2
    inside = (u > ul) & (u < ur)
    if np.any(inside):
        uu = u[inside]
        a = ul - 2 * corner_u + ur
        b = 2 * (corner_u - ul)
        c = ul - uu
        if abs(a) < 1e-9:
            t = -c / b
        else:
            t = (-b + np.sqrt(np.maximum(b * b - 4 * a * c, 0.0))) / (2 * a)
        vl, vr = corner_v - s1 * d1, corner_v + s2 * d2
        v[inside] = (1 - t) ** 2 * vl + 2 * t * (1 - t) * corner_v + t * t * vr
    return v


def synth_heap(*, megapixels: float = 1.0, aspect: float = 4 / 3, left_deg: float = 30.0,
               right_deg: float = 28.0, roll_deg: float = 0.0, kind: str = "cone",
               wall_side: str = "right", polarity: str = "dark", noise: float = 3.0,
               blur: float = 0.8, jpeg_quality: int | None = 90, grain_frac: float = 0.008,
               cap_frac: float = 0.08, shadow: bool = True, loose_seeds: int = 4,
               cut_border: str | None = None, shading: float = 0.12,
               seed: int = 0) -> SynthHeap:
    """Draw a photo-like side view of a heap with known flank angles.

    Parameters
    ----------
    megapixels, aspect : float
        Image size (width/height ratio ``aspect``).
    left_deg, right_deg : float
        Flank angles against the base line. For ``kind="wall"`` only the flank away
        from the wall is drawn (``right_deg`` is used for a wall on the left).
    roll_deg : float
        Camera roll: the whole scene (table, heap) is turned by this angle on screen
        (positive: the base descends to the right).
    kind : {"cone", "wall"}
        A free cone with two flanks, or a single slope against a vertical wall.
    wall_side : {"left", "right"}
    polarity : {"dark", "light"}
        Dark seeds on a light background, or light seeds on a dark one.
    noise : float
        Sensor noise, gray levels (standard deviation).
    blur : float
        Optical blur in pixels at 1 megapixel (scaled with the image size).
    jpeg_quality : int or None
        Encode as JPEG at this quality (the returned image is the decoded JPEG).
    grain_frac : float
        Seed size as a fraction of the image width.
    cap_frac : float
        Height of the rounded apex as a fraction of the heap height.
    shadow : bool
        Cast a soft shadow on the background.
    loose_seeds : int
        Seeds lying on the table beside the toes (separate from the heap).
    cut_border : {"left", "right"}, optional
        Shift the heap so that this image border cuts through its flank.
    seed : int

    Returns
    -------
    SynthHeap
    """
    rng = np.random.default_rng(seed)
    W = int(round(math.sqrt(megapixels * 1e6 * aspect)))
    H = int(round(W / aspect))
    grain = max(2.5, grain_frac * W)
    tl, tr = math.tan(math.radians(left_deg)), math.tan(math.radians(right_deg))
    roll = math.radians(roll_deg)

    # Heap geometry in the base frame (u along the table edge, v up), in pixels.
    if kind == "cone":
        reach = 1 / tl + 1 / tr
        h_corner = min(0.85 * W / reach, 0.5 * H)
        corner_u = h_corner * (1 / tl - 1 / tr) / 2
        s1, s2 = tl, -tr
        d1, d2 = cap_frac * h_corner / tl, cap_frac * h_corner / tr
        toes = (corner_u - h_corner / tl, corner_u + h_corner / tr)
        wall_u = None
    elif kind == "wall":
        ang = right_deg if wall_side == "left" else left_deg
        t = math.tan(math.radians(ang))
        h_corner = min(0.62 * W * t, 0.45 * H)
        run = h_corner / t
        plateau = 0.12 * W
        if wall_side == "right":
            wall_u = 0.5 * (run + plateau)
            corner_u = wall_u - plateau
            s1, s2 = t, 0.0
            toes = (corner_u - run, None)
        else:
            wall_u = -0.5 * (run + plateau)
            corner_u = wall_u + plateau
            s1, s2 = 0.0, -t
            toes = (None, corner_u + run)
        d1 = d2 = cap_frac * h_corner / t
    else:
        raise ValueError(f"kind must be 'cone' or 'wall', not {kind!r}")
    base_x = W / 2 + rng.uniform(-0.03, 0.03) * W
    base_y = H * rng.uniform(0.70, 0.80)
    if cut_border == "left":
        base_x += W / 2 - (corner_u - 0.5 * h_corner / tl) + 0.5 * W - W
        base_x = -corner_u + 0.25 * h_corner / tl + 0.02 * W
    elif cut_border == "right":
        base_x = W - corner_u - 0.25 * h_corner / tr - 0.02 * W

    ys, xs = np.mgrid[0:H, 0:W].astype(np.float32)
    dx, dy = xs - base_x, ys - base_y
    cr, sr = math.cos(roll), math.sin(roll)
    u = dx * cr + dy * sr
    v = dx * sr - dy * cr
    del xs, ys, dx, dy
    prof = _profile(u, corner_u, h_corner, s1, s2, d1, d2).astype(np.float32)
    if wall_u is not None:
        beyond = (u > wall_u) if wall_side == "right" else (u < wall_u)
        prof[beyond] = -1e6
    heap_alpha = np.clip(prof - v + 0.5, 0, 1) * np.clip(v + 0.5, 0, 1)

    # Tones: heap vs background, table in between or like either.
    if polarity == "dark":
        bg_tone, heap_tone = rng.uniform(165, 225), rng.uniform(45, 105)
    else:
        bg_tone, heap_tone = rng.uniform(25, 80), rng.uniform(155, 225)
    table_tone = rng.uniform(min(bg_tone, heap_tone) + 15, max(bg_tone, heap_tone) - 15)
    gx, gy = rng.uniform(-0.25, 0.25, 2)
    yy = np.linspace(-0.5, 0.5, H, dtype=np.float32)[:, None]
    xx = np.linspace(-0.5, 0.5, W, dtype=np.float32)[None, :]
    background = bg_tone * (1 + gx * xx + gy * yy)
    if shadow:
        # (blurred at 1/8 scale: a 0.04 W kernel at full size is slow)
        small = cv2.resize(heap_alpha, (max(1, W // 8), max(1, H // 8)),
                           interpolation=cv2.INTER_AREA)
        sh = cv2.resize(cv2.GaussianBlur(small, (0, 0), 0.005 * W), (W, H),
                        interpolation=cv2.INTER_LINEAR)
        shift = int(rng.uniform(0.03, 0.08) * W) * (1 if rng.random() < 0.5 else -1)
        sh = np.roll(sh, shift, axis=1)
        # A soft shadow, kept shallower than the heap/background contrast (a shadow as
        # dark as the seeds would make the heap's outline itself ambiguous).
        background = background - rng.uniform(0.1, 0.3) * abs(bg_tone - heap_tone) * sh
    table = (v < 0).astype(np.float32)
    table_alpha = np.clip(0.5 - v, 0, 1)
    table_img = table_tone * (1 + 0.15 * yy) * np.ones_like(v)
    # A bright edge line along the table top.
    edge = np.exp(-0.5 * ((v + 0.6 * grain * 0.3) / max(0.6, 0.15 * grain)) ** 2)
    table_img = table_img + 25 * edge * np.sign(bg_tone - heap_tone) * table
    img = background * (1 - table_alpha) + table_img * table_alpha
    if wall_u is not None:
        thick = max(3.0, 0.012 * W)
        off = (u - wall_u) if wall_side == "right" else (wall_u - u)
        plate = np.clip(thick - np.abs(off - thick / 2) + 0.5, 0, 1) * (v > -1) * (
            v < 1.35 * h_corner)
        wall_tone = bg_tone + (-18 if polarity == "light" else 18) * 0.5
        img = img * (1 - plate) + wall_tone * plate
    del table, table_alpha, table_img, edge, background

    # Seed texture: grain-sized mottling with darker gaps, lit from one side.
    # (drawn at a scale of grain/6 per sample and enlarged: same look, much faster)
    k = max(1.0, grain / 6)
    hs, ws = max(8, int(H / k)), max(8, int(W / k))
    tex = cv2.GaussianBlur(rng.standard_normal((hs, ws)).astype(np.float32), (0, 0),
                           grain / 3 / k)
    tex = cv2.resize(tex, (W, H), interpolation=cv2.INTER_CUBIC)
    tex /= tex.std() + 1e-6
    width_u = max(abs(corner_u - (toes[0] if toes[0] is not None else corner_u)),
                  abs((toes[1] if toes[1] is not None else corner_u) - corner_u), 1.0)
    shade = 1 + shading * np.tanh(-(u - corner_u) / (0.5 * width_u))
    heap_img = heap_tone * shade * (1 + 0.10 * tex)
    img = img * (1 - heap_alpha) + heap_img * heap_alpha
    del tex, shade, heap_img, u, v, prof

    # Grains on the surface: ellipses centred on the flank lines (same offsets all along,
    # so the visible edge stays parallel to the line), plus a few proud single seeds.
    canvas = np.clip(img, 0, 255).astype(np.uint8)
    def to_xy(uu, vv):
        return base_x + uu * cr + vv * sr, base_y + uu * sr - vv * cr
    segs = []
    if toes[0] is not None:
        segs.append((toes[0], corner_u - d1, s1))
    if toes[1] is not None:
        segs.append((corner_u + d2, toes[1], s2))
    if kind == "wall":
        lo, hi = (corner_u + d2, wall_u) if wall_side == "right" else (wall_u, corner_u - d1)
        segs.append((lo, hi, 0.0))
    seeds = []
    for ua, ub, s in segs:
        length = abs(ub - ua) * math.sqrt(1 + s * s)
        n = int(length / (0.55 * grain))
        if n < 2:
            continue
        tpos = np.sort(rng.uniform(0, 1, n))
        for tt in tpos:
            uu = ua + tt * (ub - ua)
            vv = _profile(np.array([uu]), corner_u, h_corner, s1, s2, d1, d2)[0]
            if kind == "wall" and ((wall_side == "right" and uu > wall_u - grain)
                                   or (wall_side == "left" and uu < wall_u + grain)):
                continue
            if vv < 0.6 * grain:
                continue
            nrm = np.array([-s, 1.0]) / math.sqrt(1 + s * s)
            off = rng.uniform(-0.55, 0.05) * grain
            seeds.append((uu + off * nrm[0], vv + off * nrm[1]))
    n_proud = max(1, len(seeds) // 60)
    proud_idx = rng.choice(len(seeds), size=min(n_proud, len(seeds)), replace=False) \
        if seeds else []
    proud = set(np.atleast_1d(proud_idx).tolist())
    grains_drawn = np.zeros((H, W), np.uint8)  # their coverage, for the outline's truth
    for k, (uu, vv) in enumerate(seeds):
        lift = 0.9 * grain if k in proud else 0.0
        x, y = to_xy(uu, vv + lift)
        tone = heap_tone * rng.uniform(0.85, 1.15)
        shape = ((int(round(x * 16)), int(round(y * 16))),
                 (int(round(0.5 * grain * 16)), int(round(0.32 * grain * 16))),
                 float(rng.uniform(0, 180)), 0, 360)
        cv2.ellipse(canvas, *shape, float(np.clip(tone, 0, 255)), -1, cv2.LINE_AA, 4)
        if not lift:  # (a seed standing proud sits on the slope, it is not of it)
            cv2.ellipse(grains_drawn, *shape, 255, -1, cv2.LINE_AA, 4)
    outline = np.maximum(heap_alpha, grains_drawn.astype(np.float32) / 255)
    corner, inside = to_xy(corner_u, h_corner), to_xy(corner_u, 0.3 * h_corner)
    drawn = {side: None if toe is None else angle + outline_tilt(
        outline, to_xy(toe, 0.0), corner, inside, grain, OUTLINE_WINDOW)
        for side, toe, angle in (("left", toes[0], left_deg), ("right", toes[1], right_deg))}
    del outline, grains_drawn, heap_alpha
    # Loose seeds on the table, clear of the toes.
    for _ in range(loose_seeds):
        side_toes = [t for t in toes if t is not None]
        if not side_toes:
            break
        t0 = side_toes[int(rng.integers(len(side_toes)))]
        sign = -1 if t0 == min(side_toes) and (toes[0] is not None and t0 == toes[0]) else 1
        uu = t0 + sign * rng.uniform(3, 10) * grain
        x, y = to_xy(uu, 0.3 * grain)
        if 0 <= x < W and 0 <= y < H:
            cv2.ellipse(canvas, (int(round(x * 16)), int(round(y * 16))),
                        (int(0.5 * grain * 16), int(0.3 * grain * 16)), float(rng.uniform(0, 180)),
                        0, 360, float(heap_tone), -1, cv2.LINE_AA, 4)

    # Optics and sensor: blur, colour cast, noise, compression.
    img = canvas.astype(np.float32)
    sigma = blur * math.sqrt(megapixels)
    if sigma > 0.2:
        img = cv2.GaussianBlur(img, (0, 0), sigma)
    cast = np.array([0.88, 0.98, 1.08], np.float32) if polarity == "light" else np.array(
        [0.95, 1.0, 1.05], np.float32)
    bgr = img[:, :, None] * cast[None, None, :]
    bgr += rng.standard_normal(bgr.shape, dtype=np.float32) * noise
    image = np.clip(bgr, 0, 255).astype(np.uint8)
    del bgr, img
    jpeg = None
    if jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        jpeg = buf.tobytes()
        image = cv2.imdecode(buf, cv2.IMREAD_COLOR)

    apex_v = float(_profile(np.array([corner_u]), corner_u, h_corner, s1, s2, d1, d2)[0])
    ax_, ay_ = to_xy(corner_u, apex_v)
    truth = {
        "kind": kind, "wall_side": wall_side if kind == "wall" else None,
        "left_deg": (left_deg if (kind == "cone" or wall_side == "right") else None),
        "right_deg": (right_deg if (kind == "cone" or wall_side == "left") else None),
        "left_outline_deg": drawn["left"], "right_outline_deg": drawn["right"],
        "roll_deg": roll_deg, "height_px": float(h_corner), "apex_px": (float(ax_), float(ay_)),
        "base_point_px": (float(base_x), float(base_y)), "width": W, "height": H,
        "megapixels": megapixels, "polarity": polarity, "noise": noise, "blur": blur,
        "jpeg_quality": jpeg_quality, "grain_px": grain, "seed": seed,
    }
    return SynthHeap(image, jpeg, truth)


# -- the repository's sample images ----------------------------------------------------------

#: Parameters of the sample images in ``images/`` (file name -> synth_heap keywords).
SAMPLES = {
    "heap_dark_01.jpg": dict(megapixels=0.8, left_deg=27.5, right_deg=31.0, roll_deg=1.2,
                             polarity="dark", noise=3, blur=0.8, jpeg_quality=88, seed=101),
    "heap_light_02.jpg": dict(megapixels=1.0, left_deg=33.0, right_deg=29.0, roll_deg=-2.0,
                              polarity="light", noise=4, blur=1.0, jpeg_quality=75, seed=102),
    "heap_steep_03.jpg": dict(megapixels=0.6, left_deg=38.5, right_deg=36.0, roll_deg=0.5,
                              polarity="dark", noise=5, blur=1.2, jpeg_quality=65, seed=103),
    "heap_shallow_04.jpg": dict(megapixels=1.2, aspect=16 / 9, left_deg=19.0, right_deg=22.5,
                                roll_deg=2.5, polarity="light", noise=2, blur=0.6,
                                jpeg_quality=92, seed=104),
    "heap_pepper_05.jpg": dict(megapixels=2.0, left_deg=27.56, right_deg=27.0, roll_deg=-0.8,
                               polarity="light", noise=3, blur=0.9, jpeg_quality=85,
                               grain_frac=0.006, seed=105),
    "heap_noisy_06.jpg": dict(megapixels=0.5, left_deg=24.0, right_deg=30.0, roll_deg=-3.0,
                              polarity="dark", noise=8, blur=1.5, jpeg_quality=60, seed=106),
    "wall_right_07.jpg": dict(megapixels=0.8, kind="wall", wall_side="right", left_deg=31.0,
                              roll_deg=0.7, polarity="dark", noise=3, blur=0.8,
                              jpeg_quality=85, seed=107),
    "wall_left_08.jpg": dict(megapixels=0.8, kind="wall", wall_side="left", right_deg=26.0,
                             roll_deg=-1.5, polarity="light", noise=3, blur=0.8,
                             jpeg_quality=85, seed=108),
    "heap_large_09.jpg": dict(megapixels=4.0, left_deg=35.0, right_deg=32.0, roll_deg=1.8,
                              polarity="dark", noise=3, blur=1.0, jpeg_quality=80, seed=109),
}

TRUTH_COLUMNS = ["file", "kind", "left_deg", "right_deg", "notes"]


def write_samples(out, samples: dict | None = None) -> list[Path]:
    """Generate the sample images into ``out`` and write ``out/truth.csv``.

    Rows of other kinds already in ``truth.csv`` (e.g. ``render`` rows added by the
    renderer) are kept; rows of files generated here are replaced.
    """

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    samples = samples or SAMPLES
    written, rows = [], []
    for name, params in samples.items():
        h = synth_heap(**params)
        written.append(h.write(out / name))
        t = h.truth
        note = (f"{t['kind']}; roll {t['roll_deg']:+.1f} deg; {t['polarity']} heap; "
                f"{t['width']}x{t['height']} px; JPEG q{t['jpeg_quality']}; seed {t['seed']}")
        rows.append({"file": name, "kind": "synthetic-photo",
                     "left_deg": "" if t["left_deg"] is None else f"{t['left_deg']:.2f}",
                     "right_deg": "" if t["right_deg"] is None else f"{t['right_deg']:.2f}",
                     "notes": note})
    update_truth(out / "truth.csv", rows)
    return written


def update_truth(path, rows: list[dict]) -> None:
    """Merge ``rows`` (dicts with :data:`TRUTH_COLUMNS` keys) into the ``truth.csv`` at
    ``path``: rows of the same file are replaced, all other rows and extra columns are kept,
    and the file is rewritten atomically."""
    from reposekit.io import atomic_write_text

    path = Path(path)
    names = {r["file"] for r in rows}
    keep, extra_cols = [], []
    if path.exists():
        with open(path, newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            extra_cols = [c for c in (reader.fieldnames or []) if c not in TRUTH_COLUMNS]
            keep = [r for r in reader if r.get("file") not in names]
    cols = TRUTH_COLUMNS + extra_cols
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows + keep:
        w.writerow({c: r.get(c, "") for c in cols})
    atomic_write_text(path, buf.getvalue())


def read_truth(path) -> dict[str, dict]:
    """Read a ``truth.csv``: file name -> row, angles as floats (None when empty).

    Extra columns are kept as strings; rows without a file name are skipped.
    """
    out = {}
    with open(path, newline="", encoding="utf-8") as fh:
        for row in csv.DictReader(fh):
            name = (row.get("file") or "").strip()
            if not name:
                continue
            rec = {k: (v.strip() if isinstance(v, str) else v) for k, v in row.items() if k}
            for key in ("left_deg", "right_deg"):
                val = rec.get(key)
                try:
                    rec[key] = float(val) if val not in (None, "") else None
                except ValueError:
                    rec[key] = None
            out[name] = rec
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m reposekit.synth",
                                description="Regenerate the sample heap images and truth.csv.")
    p.add_argument("--out", default="images", help="output folder (default: images)")
    args = p.parse_args(argv)
    for path in write_samples(args.out):
        print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
