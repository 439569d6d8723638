"""Accuracy of ``measure`` on bench scenes from a third generator, written apart from the
reading.

This generator was written from the text of issues 16 and 19 alone, by a session that did
not read :mod:`reposekit.imaging`, :mod:`reposekit.synth` or :mod:`reposekit.synth_scenes`:
its conventions, textures and framing are its own, so it checks the reading outside the
cases it was developed on. It builds each scene in 3-D and renders it 3x supersampled: a
cone of seeds (20-45 deg, upright or leaning by up to 0.15 of its radius), each seed an
ellipse 2-8 px long with a dark rim, shaded by the lamp; a wall (painted, tiled with grout
lines, or a board); a table top (wood with curved grain and knots, laminate, cork, white or
grey plastic, a printed cutting mat); its front edge, face and a dark cloth or floor; a lamp
low at one side casting the heap's shadow (20-60 % darker, penumbra 1-10 px); a light
gradient (5-25 %), vignetting (0-25 %), loose seeds (0-30), a third of the heaps within 6 %
of the table's gray; cameras 0-20 deg above the table, rolled up to 3 deg; 900-2000 px wide,
blur, noise and JPEG 75-95.

Truth: the angles of the two tangent lines from the projected apex to the projected
footprint (an ellipse), to the table's direction in the picture (the cone's silhouette;
``tangent_points``). Geometry (world units, base radius r = 1): X the picture's
horizontal, Y depth, Z up; orthographic camera at elevation e: u = X, v = Y sin e + Z cos e
(v up), the footprint an ellipse of semi-axes (1, sin e), the apex (dx, 0, h) at
(dx, h cos e). Roll: positive = the picture's content turned counter-clockwise on screen.
Pixel coordinates in the truth: x right, y down, pixel centres at integers. Its checks: the
tangent angles equal atan(h / r) at e = 0 (to 1e-14 deg) and a brute-force hull of the
ellipse (to 4e-9 deg; ``--check``); straight lines fitted to the heap's drawn mask, checked
by its author on 25 scenes and not rerun here, lie within 0.11 deg of them (a 0.04 deg
shallower bias: the grains' outline).

Usage::

    python benchmarks/independent_scenes.py --seeds 0-119          # measure; print JSON
    python benchmarks/independent_scenes.py --seeds 0-119 --out DIR  # write JPEGs + truth
    python benchmarks/independent_scenes.py --check                  # the truth's geometry
"""

import argparse
import csv
import json
import math
import os
import sys
import time

import cv2
import numpy as np

SS = 3  # supersampling factor


# ----------------------------------------------------------------------------- geometry
def tangent_points(px, py, a, b):
    """Tangent lines from external point P=(px,py) (v up) to ellipse u^2/a^2+v^2/b^2=1.

    Lines v = m u + c touch the ellipse iff c^2 = a^2 m^2 + b^2; with c = py - m px:
    m^2 (px^2-a^2) - 2 px py m + (py^2-b^2) = 0.  Touch point: (-m a^2/c, b^2/c).
    Works for b = 0 (degenerate ellipse = segment).  Returns ((uL,vL),(uR,vR)).
    """
    A = px * px - a * a
    B = -2.0 * px * py
    C = py * py - b * b
    disc = B * B - 4 * A * C
    sq = math.sqrt(max(disc, 0.0))
    pts = []
    for m in ((-B + sq) / (2 * A), (-B - sq) / (2 * A)):
        c = py - m * px
        pts.append((-m * a * a / c, b * b / c))
    pts.sort()
    return pts[0], pts[1]


def flank_angles(dx, h, e_rad, r=1.0):
    """Image-plane flank angles (deg) of an (oblique) cone: apex (dx,0,h), base radius r."""
    px, py = dx, h * math.cos(e_rad)
    (uL, vL), (uR, vR) = tangent_points(px, py, r, r * math.sin(e_rad))
    left = math.degrees(math.atan2(py - vL, px - uL))
    right = math.degrees(math.atan2(py - vR, uR - px))
    return left, right, (uL, vL), (uR, vR)


def flank_angles_numeric(dx, h, e_rad, n=200000):
    """Brute-force check: supporting lines of hull(apex, ellipse)."""
    th = np.linspace(0, 2 * np.pi, n, endpoint=False)
    u = np.cos(th)
    v = np.sin(th) * math.sin(e_rad)
    px, py = dx, h * math.cos(e_rad)
    ang = np.arctan2(py - v, px - u)  # direction from point to apex
    left = math.degrees(ang.min())  # left flank: smallest elevation of apex seen from left pts
    angr = np.arctan2(py - v, u - px)
    right = math.degrees(angr.min())
    return left, right


# ----------------------------------------------------------------------------- helpers
def smooth_noise(rng, rows, cols, cell_r, cell_c):
    gr = max(2, int(rows / max(cell_r, 1e-3)) + 3)
    gc = max(2, int(cols / max(cell_c, 1e-3)) + 3)
    g = rng.standard_normal((gr, gc)).astype(np.float32)
    return cv2.resize(g, (cols, rows), interpolation=cv2.INTER_CUBIC)


def line_coverage(lo, hi, period, width, offset):
    """Fraction of [lo,hi] covered by periodic lines [k*period+offset, +width]."""

    def F(x):
        x = x - offset
        k = np.floor(x / period)
        return k * width + np.clip(x - k * period, 0, width)

    return (F(hi) - F(lo)) / (hi - lo)


def gray_of(rgb):
    return 0.299 * rgb[0] + 0.587 * rgb[1] + 0.114 * rgb[2]


HEAP_COLOURS = {
    "wheat": (0.78, 0.60, 0.36),
    "rapeseed": (0.20, 0.13, 0.11),
    "millet": (0.86, 0.73, 0.38),
    "mustard": (0.80, 0.62, 0.22),
    "flax": (0.52, 0.32, 0.17),
    "red_lentil": (0.86, 0.46, 0.26),
    "green_lentil": (0.46, 0.50, 0.30),
    "poppy": (0.34, 0.37, 0.43),
    "quinoa": (0.88, 0.80, 0.62),
    "sesame": (0.90, 0.85, 0.72),
    "rice": (0.93, 0.91, 0.86),
    "barley": (0.74, 0.64, 0.44),
    "mung": (0.30, 0.50, 0.20),
    "buckwheat": (0.46, 0.35, 0.25),
    "chia": (0.40, 0.38, 0.36),
}
TABLES = ["wood", "laminate", "cork", "plastic_white", "plastic_grey", "cutting_mat"]
WALLS = ["painted", "tiles", "board"]


def jitter(rng, c, amt=0.04):
    return np.clip(np.array(c) * (1 + rng.uniform(-amt, amt, 3)), 0, 1)


# ----------------------------------------------------------------------------- textures
def table_texture(rng, kind, base, rows, cols, s, row_density):
    """Top-view texture of the table, cols at s px/unit (X), rows at row_density px/unit (Y)."""
    base = np.array(base, np.float32)
    yy = (np.arange(rows, dtype=np.float32) / row_density)[:, None]  # Y units (from back)
    xx = (np.arange(cols, dtype=np.float32) / s)[None, :]  # X units
    ones = np.ones((rows, cols), np.float32)
    if kind == "wood":
        along_x = rng.random() < 0.5  # grain direction
        spacing = rng.uniform(7, 18) / s  # units (7-18 final px)
        # coordinates along (a) and across (b) the grain
        if along_x:
            a, b = xx * ones, yy * ones
            w = smooth_noise(rng, rows, cols, 0.35 * row_density, 1.2 * s)
        else:
            a, b = yy * ones, xx * ones
            w = smooth_noise(rng, rows, cols, 1.2 * row_density, 0.35 * s)
        w2 = smooth_noise(rng, rows, cols, 0.12 * row_density, 0.12 * s)
        warp = w * rng.uniform(1.5, 3.5) * spacing + w2 * 0.4 * spacing
        knot_dark = np.zeros_like(ones)
        nk = rng.integers(1, 3)
        A_ext = a.max()
        B_ext = b.max()
        for _ in range(nk):
            ka = rng.uniform(0.15, 0.85) * A_ext
            kb = rng.uniform(0.2, 0.8) * B_ext
            sig = rng.uniform(2.5, 5.0) * spacing
            d2 = ((a - ka) / (2.2 * sig)) ** 2 + ((b - kb) / sig) ** 2
            G = np.exp(-d2)
            warp += rng.choice([-1, 1]) * rng.uniform(1.6, 2.6) * sig * G
            knot_dark = np.maximum(knot_dark, np.exp(-d2 * 6.0))
        phase = 2 * np.pi * (b + warp) / spacing
        p = (0.5 + 0.5 * np.sin(phase)) ** 3
        fib = smooth_noise(
            rng, rows, cols, 0.02 * row_density if along_x else 2.0, 2.0 if along_x else 0.02 * s
        )
        tone = smooth_noise(rng, rows, cols, 0.8 * row_density, 0.8 * s)
        depth = rng.uniform(0.12, 0.25)
        f = (1 - depth * p) * (1 + 0.03 * fib + 0.05 * tone) * (1 - 0.45 * knot_dark)
    elif kind == "laminate":
        speck = rng.standard_normal((rows, cols)).astype(np.float32)
        blot = smooth_noise(rng, rows, cols, 0.3 * row_density, 0.3 * s)
        f = 1 + 0.035 * speck + 0.02 * blot
        fl = rng.random((rows, cols)) < 0.004
        f[fl] *= rng.uniform(0.8, 0.9)
    elif kind == "cork":
        g1 = smooth_noise(rng, rows, cols, 4.0 / s * row_density, 4.0)
        g2 = smooth_noise(rng, rows, cols, 1.5 / s * row_density, 1.5)
        f = 1 + 0.10 * g1 + 0.06 * g2
        f = np.where(g1 > 1.3, f * 0.75, f)
        f = np.where(g2 < -1.6, f * 1.12, f)
    elif kind in ("plastic_white", "plastic_grey"):
        sheen = smooth_noise(rng, rows, cols, 1.5 * row_density, 1.5 * s)
        f = 1 + 0.02 * sheen + 0.008 * rng.standard_normal((rows, cols)).astype(np.float32)
    elif kind == "cutting_mat":
        per = rng.uniform(26, 34) / s  # units
        lw = rng.uniform(1.0, 1.6) / s
        offx, offy = rng.uniform(0, per, 2)
        y0 = np.arange(rows) / row_density
        y1 = (np.arange(rows) + 1) / row_density
        x0 = np.arange(cols) / s
        x1 = (np.arange(cols) + 1) / s
        rl = line_coverage(y0, y1, per, lw, offy).astype(np.float32)
        cl = line_coverage(x0, x1, per, lw, offx).astype(np.float32)
        rl5 = line_coverage(y0, y1, 5 * per, 2 * lw, offy).astype(np.float32)
        cl5 = line_coverage(x0, x1, 5 * per, 2 * lw, offx).astype(np.float32)
        cov = np.maximum(
            np.maximum(rl[:, None], cl[None, :]), np.maximum(rl5[:, None], cl5[None, :])
        )
        f = 1 + 0.01 * rng.standard_normal((rows, cols)).astype(np.float32)
        col_line = np.clip(base * 0.4 + 0.55, 0, 1)
        img = f[..., None] * base[None, None, :] * (1 - cov[..., None]) + cov[..., None] * col_line
        return img.astype(np.float32)
    else:
        raise ValueError(kind)
    return (f[..., None] * base[None, None, :]).astype(np.float32)


def wall_texture(rng, kind, base, rows, cols, cos_e):
    base = np.array(base, np.float32)
    yy = np.arange(rows, dtype=np.float32)[:, None]
    if kind == "painted":
        g = rng.uniform(0.03, 0.10) * (yy / max(rows, 1) - 0.5) * rng.choice([-1, 1])
        f = (
            1
            + g
            + 0.006 * rng.standard_normal((rows, cols)).astype(np.float32)
            + 0.006 * smooth_noise(rng, rows, cols, 300, 300)
        )
        return (f[..., None] * base).astype(np.float32)
    if kind == "board":
        f = (
            1
            + 0.005 * smooth_noise(rng, rows, cols, 120, 120)
            + 0.008 * rng.standard_normal((rows, cols)).astype(np.float32)
        )
        return (f[..., None] * base).astype(np.float32)
    # tiles: square tiles of side T px (vertical foreshortening cos e), grout gw px
    T = rng.uniform(40, 80)
    gw = rng.uniform(1.0, 2.5)
    Tv = T * cos_e
    ox, oy = rng.uniform(0, T), rng.uniform(0, Tv)
    y0 = np.arange(rows) - 0.5
    x0 = np.arange(cols) - 0.5
    rl = line_coverage(y0, y0 + 1, Tv, gw * cos_e, oy).astype(np.float32)
    cl = line_coverage(x0, x0 + 1, T, gw, ox).astype(np.float32)
    cov = np.maximum(rl[:, None], cl[None, :])
    ti = np.floor((np.arange(rows) - oy) / Tv).astype(int)
    tj = np.floor((np.arange(cols) - ox) / T).astype(int)
    tv = rng.uniform(-0.03, 0.03, (ti.max() - ti.min() + 1, tj.max() - tj.min() + 1)).astype(
        np.float32
    )
    per_tile = tv[(ti - ti.min())[:, None], (tj - tj.min())[None, :]]
    grout = base * rng.uniform(0.55, 0.8)
    f = 1 + per_tile + 0.005 * rng.standard_normal((rows, cols)).astype(np.float32)
    img = (f[..., None] * base) * (1 - cov[..., None]) + cov[..., None] * grout
    return img.astype(np.float32)


def to_u8(a):
    return cv2.convertScaleAbs(np.asarray(a, np.float32), alpha=255.0)  # round + saturate


# ----------------------------------------------------------------------------- scene
def make_scene(seed):
    rng = np.random.default_rng(seed)
    T = {}
    # ---- image size
    W = int(rng.integers(450, 1001)) * 2
    aspect = "4:3" if rng.random() < 0.5 else "3:2"
    H = int(round(W * (3 / 4 if aspect == "4:3" else 2 / 3)))
    # ---- cone
    oblique = bool(rng.random() < 0.5)
    for _ in range(1000):
        nominal = rng.uniform(20, 45)
        h = math.tan(math.radians(nominal))
        dx = rng.uniform(0.03, 0.15) * rng.choice([-1, 1]) if oblique else 0.0
        cl = math.degrees(math.atan(h / (1 + dx)))
        cr = math.degrees(math.atan(h / (1 - dx)))
        if 20 <= cl <= 45 and 20 <= cr <= 45:
            break
    e_deg = rng.uniform(0, 20)
    e = math.radians(e_deg)
    roll = rng.uniform(-3, 3)
    left_deg, right_deg, tpL, tpR = flank_angles(dx, h, e)
    # ---- framing
    f = rng.uniform(0.35, 0.65)
    face_frac = rng.uniform(0.025, 0.06)
    strip_px = rng.uniform(1.0, 4.0)
    for _ in range(200):
        s = f * W / 2.0  # px per unit (final)
        gf = rng.uniform(0.15, 1.5)
        gb = rng.uniform(0.2, 1.6)
        Yf, Yb = -(1 + gf), 1 + gb
        apex_v = h * math.cos(e) * s
        vf = Yf * math.sin(e) * s
        need = apex_v - vf + strip_px + face_frac * H
        if need <= 0.85 * H:
            break
        f *= 0.97
    off_max = min(0.10, 0.40 - f / 2)
    cx_f = W * (0.5 + rng.uniform(-off_max, off_max))
    below = strip_px + face_frac * H - vf  # px from footprint centre to bottom of front face
    lo = max(0.08 * H + apex_v, 0.72 * H - below)
    hi = 0.95 * H - below
    cy_f = rng.uniform(lo, max(lo, hi))
    # ---- canvas (unrolled, padded so the rolled crop is fully covered)
    pad = int(math.ceil((W + H) * math.sin(math.radians(abs(roll))) / 2)) + 6
    Wc, Hc = W + 2 * pad, H + 2 * pad
    cx, cy = cx_f + pad, cy_f + pad  # 1x canvas coords of footprint centre

    def w2c(u, v):  # world image-plane (u,v up) -> 1x canvas
        return cx + np.asarray(u) * s, cy - np.asarray(v) * s

    def c2ss(x, y):
        return SS * np.asarray(x) + 1, SS * np.asarray(y) + 1

    # rows (1x canvas, continuous) of horizontal boundaries
    y_back = cy - Yb * math.sin(e) * s
    y_front = cy - Yf * math.sin(e) * s
    y_strip = y_front + strip_px
    y_face = y_strip + face_frac * H
    # ---- colours / materials
    table = TABLES[rng.integers(len(TABLES))]
    tcol = {
        "wood": [(0.72, 0.55, 0.36), (0.80, 0.66, 0.46), (0.47, 0.32, 0.21), (0.78, 0.60, 0.45)],
        "laminate": [(0.82, 0.80, 0.75), (0.62, 0.62, 0.60), (0.75, 0.70, 0.62)],
        "cork": [(0.66, 0.50, 0.33), (0.60, 0.45, 0.30)],
        "plastic_white": [(0.90, 0.90, 0.88)],
        "plastic_grey": [(0.58, 0.59, 0.60), (0.68, 0.68, 0.70), (0.45, 0.46, 0.47)],
        "cutting_mat": [(0.16, 0.45, 0.30), (0.15, 0.25, 0.45), (0.33, 0.34, 0.35)],
    }[table]
    table_rgb = jitter(rng, tcol[rng.integers(len(tcol))])
    wall = WALLS[rng.integers(len(WALLS))]
    wall_rgb = {
        "painted": jitter(
            rng,
            [(0.88, 0.86, 0.80), (0.80, 0.85, 0.88), (0.90, 0.88, 0.84), (0.78, 0.80, 0.74)][
                rng.integers(4)
            ],
        ),
        "tiles": jitter(
            rng, [(0.92, 0.92, 0.90), (0.86, 0.82, 0.74), (0.78, 0.86, 0.90)][rng.integers(3)]
        ),
        "board": np.array([rng.uniform(0.68, 0.85)] * 3) * jitter(rng, (1, 1, 1), 0.02),
    }[wall]
    gray_close = bool(rng.random() < 1 / 3)
    names = list(HEAP_COLOURS)
    tg = gray_of(table_rgb)
    tch = table_rgb / max(tg, 1e-6)
    for _ in range(200):
        name = names[rng.integers(len(names))]
        c = jitter(rng, HEAP_COLOURS[name], 0.05)
        # gray-close scenes: prefer a hue different from the table's (gray matched after rendering)
        if gray_close and np.abs(c / gray_of(c) - tch).sum() < 0.15 and rng.random() < 0.8:
            continue
        break
    heap_rgb = np.clip(c, 0, 1)
    heap_colour = name
    # ---- light
    lamp_side = 1 if rng.random() < 0.5 else -1  # +1 = lamp on the right
    # lamp height chosen so that the apex shadow falls 1.25-2.4 r beyond the footprint centre
    # (a cone lit from above its flank angle casts no shadow beyond its own base)
    for _ in range(50):
        ell_s = rng.uniform(1.25, 2.4)
        az = math.radians(rng.uniform(-35, 35))
        alt = math.atan(h / ell_s)
        L = np.array(
            [lamp_side * math.cos(alt) * math.cos(az), math.cos(alt) * math.sin(az), math.sin(alt)]
        )
        Sx = dx - h * L[0] / L[2]
        Sy = -h * L[1] / L[2]
        if Yf + 0.05 < Sy < Yb - 0.05:
            break
    else:
        L = np.array([lamp_side * math.cos(alt), 0.0, math.sin(alt)])
        Sx = dx - h * L[0] / L[2]
        Sy = 0.0
    shadow_dark = rng.uniform(0.20, 0.60)
    penumbra = rng.uniform(1, 10)
    # ---- background at supersampled resolution (uint8)
    Ws, Hs = Wc * SS, Hc * SS
    canvas = np.zeros((Hs, Ws, 3), np.uint8)

    def ssrow(y):  # first ss row whose centre lies below canvas 1x boundary y (pixel-centre coords)
        return int(np.clip(math.ceil(SS * (y + 0.5) - 0.5), 0, Hs))

    rb, rf, rs, rface = ssrow(y_back), ssrow(y_front), ssrow(y_strip), ssrow(y_face)
    rf = max(rf, rb)
    rs = max(rs, rf)
    rface = max(rface, rs)
    # wall
    wrows = int(math.ceil(rb / SS)) + 2
    wt = wall_texture(rng, wall, wall_rgb, wrows, Wc, math.cos(e))
    canvas[:rb] = cv2.resize(to_u8(wt), (Ws, wrows * SS), interpolation=cv2.INTER_LINEAR)[:rb]
    # table top band
    if rf > rb:
        nrows = rf - rb
        row_density = nrows / (Yb - Yf)  # texture rows (= ss rows) per unit of table depth Y
        # texture rows = ss rows in band (Y from back edge to front)
        tt = table_texture(rng, table, table_rgb, nrows, Wc, s, row_density)
        canvas[rb:rf] = cv2.resize(to_u8(tt), (Ws, nrows), interpolation=cv2.INTER_LINEAR)
        table_gray_meas = float(gray_of(tt.reshape(-1, 3).mean(0))) * 255
    else:
        table_gray_meas = float(gray_of(table_rgb)) * 255
    # front edge strip and front face
    light_edge = rng.random() < 0.5
    strip_rgb = np.clip(
        table_rgb * (rng.uniform(1.2, 1.45) if light_edge else rng.uniform(0.45, 0.7)), 0, 1
    )
    if rng.random() < 0.6:
        face_rgb = np.clip(table_rgb * rng.uniform(0.55, 0.85), 0, 1)
    else:
        face_rgb = jitter(
            rng, [(0.85, 0.85, 0.83), (0.55, 0.56, 0.58), (0.30, 0.30, 0.32)][rng.integers(3)]
        )
    canvas[rf:rs] = to_u8(strip_rgb)
    if rface > rs:
        fr = rface - rs
        ff = (
            1
            + 0.01 * rng.standard_normal((fr, Wc)).astype(np.float32)
            + 0.04 * (np.arange(fr, dtype=np.float32)[:, None] / fr - 0.5)
        )
        canvas[rs:rface] = cv2.resize(
            to_u8(ff[..., None] * face_rgb), (Ws, fr), interpolation=cv2.INTER_LINEAR
        )
    # floor / cloth
    if rface < Hs:
        frows = int(math.ceil((Hs - rface) / SS)) + 2
        floor_rgb = np.array([rng.uniform(0.05, 0.2)] * 3) * jitter(rng, (1, 1, 1), 0.25)
        yy = np.arange(frows, dtype=np.float32)[:, None]
        xx = np.arange(Wc, dtype=np.float32)[None, :]
        if rng.random() < 0.5:  # weave
            per = rng.uniform(3, 6)
            pat = 0.04 * np.sin(2 * np.pi * xx / per) * np.sin(2 * np.pi * yy / per)
        else:  # faint folds
            pat = 0.08 * smooth_noise(rng, frows, Wc, 80, 250)
        fl = (1 + pat + 0.02 * rng.standard_normal((frows, Wc))).astype(np.float32)
        canvas[rface:] = cv2.resize(
            to_u8(fl[..., None] * floor_rgb), (Ws, frows * SS), interpolation=cv2.INTER_LINEAR
        )[: Hs - rface]
    # ---- shadow on the table top (hull of footprint + apex shadow), soft, clipped to band
    th = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    gx = np.concatenate([np.cos(th), [Sx]])
    gy = np.concatenate([np.sin(th), [Sy]])
    sxc, syc = c2ss(*w2c(gx, gy * math.sin(e)))
    hull = cv2.convexHull(np.stack([sxc, syc], 1).astype(np.float32)).reshape(-1, 2)
    pen_ss = penumbra * SS
    mrg = int(3 * pen_ss) + 4
    x0 = max(int(hull[:, 0].min()) - mrg, 0)
    x1 = min(int(hull[:, 0].max()) + mrg + 1, Ws)
    y0 = max(int(hull[:, 1].min()) - mrg, rb)
    y1 = min(int(hull[:, 1].max()) + mrg + 1, rf)
    if y1 > y0 and x1 > x0:
        sm = np.zeros((y1 - y0, x1 - x0), np.uint8)
        pts = np.round((hull - [x0, y0]) * 16).astype(np.int32)
        cv2.fillPoly(sm, [pts], 255, cv2.LINE_8, 4)
        smf = cv2.GaussianBlur(sm.astype(np.float32) / 255.0, (0, 0), pen_ss / 2.0)
        fac = (1 - shadow_dark * smf)[..., None]
        canvas[y0:y1, x0:x1] = np.clip(canvas[y0:y1, x0:x1] * fac + 0.5, 0, 255).astype(np.uint8)
    # ---- grains
    Lmean = rng.uniform(2.5, 7.0)  # final px
    aspect_g = rng.uniform(0.5, 0.8)
    apex_u, apex_v1 = dx, h * math.cos(e)
    # hull of heap in ss coords
    hx, hy = c2ss(
        *w2c(
            np.concatenate([np.cos(th), [apex_u]]),
            np.concatenate([np.sin(th) * math.sin(e), [apex_v1]]),
        )
    )
    heap_hull = cv2.convexHull(np.stack([hx, hy], 1).astype(np.float32)).reshape(-1, 2)
    area_final = cv2.contourArea(heap_hull) / SS**2
    cover_k = 1.8
    NMAX = 42000
    n_needed = cover_k * area_final / (math.pi / 4 * Lmean**2 * aspect_g)
    if n_needed > NMAX:
        Lmean = math.sqrt(cover_k * area_final / (math.pi / 4 * aspect_g * NMAX))
        n_needed = NMAX
    Lmean = min(Lmean, 8.0)
    n_needed = int(n_needed)
    amb = rng.uniform(0.35, 0.55)

    def normal(theta):
        n = np.stack([h * np.cos(theta), h * np.sin(theta), 1 - dx * np.cos(theta)], -1)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    # interior: area-uniform samples on the visible surface
    th_all, t_all = [], []
    got = 0
    while got < n_needed:
        m = max(1000, int((n_needed - got) * 2.2))
        tt_ = rng.random(m)
        t_ = 1 - np.sqrt(tt_)
        th_ = rng.uniform(0, 2 * np.pi, m)
        vis = (-h * np.sin(th_) * math.cos(e) + (1 - dx * np.cos(th_)) * math.sin(e)) / np.sqrt(
            h * h + (1 - dx * np.cos(th_)) ** 2
        )
        k = vis > -0.15
        th_all.append(th_[k])
        t_all.append(t_[k])
        got += k.sum()
    th_g = np.concatenate(th_all)[:n_needed]
    t_g = np.concatenate(t_all)[:n_needed]
    # silhouette grains: on the two tangent generators, t uniform (uniform density along flank)
    thL = math.atan2(tpL[1] / max(math.sin(e), 1e-12), tpL[0]) if e > 1e-9 else math.pi
    thR = math.atan2(tpR[1] / max(math.sin(e), 1e-12), tpR[0]) if e > 1e-9 else 0.0
    flank_len_final = math.hypot(apex_u - tpL[0], apex_v1 - tpL[1]) * s
    n_sil = int(2.5 * flank_len_final / Lmean) + 10
    for thS in (thL, thR):
        th_g = np.concatenate([th_g, thS + rng.normal(0, 0.01, n_sil)])
        t_g = np.concatenate([t_g, rng.random(n_sil)])
    X = (1 - t_g) * np.cos(th_g) + t_g * dx
    Y = (1 - t_g) * np.sin(th_g)
    Z = t_g * h
    uu, vv = X, Y * math.sin(e) + Z * math.cos(e)
    depth = Y * math.cos(e) - Z * math.sin(e)
    gxs, gys = c2ss(*w2c(uu, vv))
    nrm = normal(th_g)
    lam = np.clip(nrm @ L, 0, None)
    shade = amb + (1.05 - amb) * lam / max(
        1e-6, np.clip(normal(np.linspace(0, 2 * np.pi, 360)) @ L, 0, None).max()
    )
    # heap crop
    mrg = int(SS * 8) + 4
    bx0 = max(int(heap_hull[:, 0].min()) - mrg, 0)
    bx1 = min(int(heap_hull[:, 0].max()) + mrg + 1, Ws)
    by0 = max(int(heap_hull[:, 1].min()) - mrg, 0)
    by1 = min(int(heap_hull[:, 1].max()) + mrg + 1, Hs)
    crop = canvas[by0:by1, bx0:bx1].astype(np.float32) / 255.0
    hmask = np.zeros(crop.shape[:2], np.uint8)
    lmask = np.zeros_like(hmask)
    rimf = rng.uniform(0.45, 0.65)
    # ---- loose seeds on the table near the toes (behind-heap ones drawn first)
    n_loose = int(rng.integers(0, 31)) if rng.random() < 0.5 else 0
    loose = []
    if n_loose:
        side = rng.choice([-1, 1], n_loose)
        phi = np.where(side > 0, 0.0, np.pi) + rng.normal(0, 0.5, n_loose)
        rho = 1.03 + rng.exponential(0.18, n_loose)
        lX, lY = rho * np.cos(phi), rho * np.sin(phi)
        lY = np.clip(lY, Yf + 0.05, Yb - 0.05)
        Ll = np.clip(rng.normal(Lmean, 0.2 * Lmean, n_loose), 2, 8)
        lx, ly = c2ss(*w2c(lX, lY * math.sin(e)))
        ly = ly - 0.35 * Ll * SS * math.cos(e)
        lan = rng.uniform(0, 180, n_loose)
        lbr = rng.uniform(0.85, 1.15, n_loose)
        for j in np.argsort(-lY):
            ctr = (int(round((lx[j] - bx0) * 16)), int(round((ly[j] - by0) * 16)))
            ax = (int(Ll[j] * SS / 2 * 16), int(Ll[j] * SS / 2 * aspect_g * 16))
            loose.append(
                (lY[j] > 0, ctr, ax, float(lan[j]), np.clip(heap_rgb * lbr[j] * (amb + 0.5), 0, 1))
            )

    def draw_loose(behind):
        for bh, ctr, ax, an, c in loose:
            if bh != behind:
                continue
            sh = (ctr[0] - int(lamp_side * ax[1] * 0.8), ctr[1] + int(ax[1] * 0.3))
            cv2.ellipse(
                crop,
                sh,
                ax,
                an,
                0,
                360,
                tuple((table_rgb * (1 - shadow_dark)).tolist()),
                -1,
                cv2.LINE_8,
                4,
            )
            cv2.ellipse(crop, ctr, ax, an, 0, 360, tuple((c * rimf).tolist()), -1, cv2.LINE_8, 4)
            cv2.ellipse(lmask, ctr, ax, an, 0, 360, 255, -1, cv2.LINE_8, 4)
            cv2.ellipse(
                crop,
                ctr,
                (int(ax[0] * 0.7), int(ax[1] * 0.62)),
                an,
                0,
                360,
                tuple(c.tolist()),
                -1,
                cv2.LINE_8,
                4,
            )

    draw_loose(True)
    # base (interstices) fill: hull eroded by the grains' semi-minor axis
    base_m = np.zeros_like(hmask)
    cv2.fillPoly(
        base_m, [np.round((heap_hull - [bx0, by0]) * 16).astype(np.int32)], 255, cv2.LINE_8, 4
    )
    er = max(1, int(round(0.5 * Lmean * aspect_g * SS)))
    base_m = cv2.erode(
        base_m, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * er + 1, 2 * er + 1))
    )
    base_col = heap_rgb * 0.40 * (amb + 0.3)
    crop[base_m > 0] = base_col  # noqa
    hmask |= base_m
    order = np.argsort(-depth)
    n_g = len(order)
    Lg = np.clip(rng.normal(Lmean, 0.2 * Lmean, n_g), max(2.0, 0.5 * Lmean), 8.0)
    Wg = Lg * np.clip(rng.normal(aspect_g, 0.08, n_g), 0.35, 0.95)
    ang_g = rng.uniform(0, 180, n_g)
    bright = rng.uniform(0.85, 1.15, n_g)
    hue = rng.uniform(-0.03, 0.03, (n_g, 3))
    cols = np.clip(heap_rgb[None, :] * (1 + hue) * (bright * shade)[:, None], 0, 1)
    rims = (cols * rimf).tolist()
    hls = np.clip(cols * 1.3 + 0.05, 0, 1).tolist()
    cols = cols.tolist()
    hl_dir = np.array([lamp_side * 0.6, -0.8])
    CX = np.round((gxs - bx0) * 16).astype(int).tolist()
    CY = np.round((gys - by0) * 16).astype(int).tolist()
    A16 = np.round(Lg * SS / 2 * 16).astype(int).tolist()
    B16 = np.round(Wg * SS / 2 * 16).astype(int).tolist()
    ang_l = ang_g.tolist()
    lam_l = lam.tolist()
    hx16 = (hl_dir[0] * 0.4 * np.array(B16)).astype(int).tolist()
    hy16 = (hl_dir[1] * 0.4 * np.array(B16)).astype(int).tolist()
    ell = cv2.ellipse
    for i in order.tolist():
        ctr = (CX[i], CY[i])
        ax = (A16[i], B16[i])
        an = ang_l[i]
        ell(crop, ctr, ax, an, 0, 360, rims[i], -1, cv2.LINE_8, 4)
        ell(
            crop, ctr, (int(ax[0] * 0.7), int(ax[1] * 0.62)), an, 0, 360, cols[i], -1, cv2.LINE_8, 4
        )
        if ax[0] > 64 and lam_l[i] > 0.05:
            ell(
                crop,
                (ctr[0] + hx16[i], ctr[1] + hy16[i]),
                (int(ax[0] * 0.28), int(ax[1] * 0.25)),
                an,
                0,
                360,
                hls[i],
                -1,
                cv2.LINE_8,
                4,
            )
        ell(hmask, ctr, ax, an, 0, 360, 255, -1, cv2.LINE_8, 4)
    draw_loose(False)
    # ---- brightness of the heap relative to the table: gray-close scenes matched to the table's
    # mean gray (+-6 %), the others kept >= 30 gray levels away
    hm = hmask > 0
    hl_u8 = cv2.bitwise_or(hmask, lmask)
    tgm = table_gray_meas / 255.0
    idx = np.flatnonzero(hm.ravel())
    samp = crop.reshape(-1, 3)[idx[rng.integers(0, len(idx), min(len(idx), 60000))]]
    gsamp = samp @ np.array([0.299, 0.587, 0.114], np.float32)
    g0 = float(gsamp.mean())
    if gray_close:
        target = tgm * (1 + rng.uniform(-0.06, 0.06))
    else:
        target = min(g0 * rng.uniform(1.0, 1.5), 0.8)
        if abs(target - tgm) < 30 / 255:
            target = tgm - 35 / 255 if tgm > 0.45 else tgm + 35 / 255
    gain = target / max(g0, 1e-4)
    for _ in range(6):  # account for clipping at 1.0
        gm = float(
            (np.minimum(samp * gain, 1.0) @ np.array([0.299, 0.587, 0.114], np.float32)).mean()
        )
        gain *= target / max(gm, 1e-4)
    gained = np.minimum(crop * np.float32(gain), np.float32(1.0))
    cv2.copyTo(gained, hl_u8, crop)
    del gained
    heap_gray_meas = float(gray_of(np.array(cv2.mean(crop, mask=hmask)[:3]))) * 255
    canvas[by0:by1, bx0:bx1] = to_u8(crop)
    # ---- roll + downsample
    rr = math.radians(roll)
    R = np.array([[math.cos(rr), math.sin(rr)], [-math.sin(rr), math.cos(rr)]])
    c_c = np.array([(Wc - 1) / 2, (Hc - 1) / 2])
    c_o = np.array([(W - 1) / 2, (H - 1) / 2])
    t_ss = SS * c_o + 1 - R @ (SS * c_c + 1)
    M = np.hstack([R, t_ss[:, None]])
    out_ss = cv2.warpAffine(
        canvas, M, (W * SS, H * SS), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
    )
    img = cv2.resize(out_ss, (W, H), interpolation=cv2.INTER_AREA).astype(np.float32) / 255.0
    del out_ss, canvas

    def c2f(x, y):  # 1x canvas -> final image coords
        p = R @ (np.array([x, y]) - c_c) + c_o
        return float(p[0]), float(p[1])

    apex_xy = c2f(*w2c(apex_u, apex_v1))
    toeL_xy = c2f(*w2c(*tpL))
    toeR_xy = c2f(*w2c(*tpR))
    baseL_xy = c2f(*w2c(-1.0, 0.0))
    baseR_xy = c2f(*w2c(1.0, 0.0))
    # ---- photometric effects (final res)
    xs = (np.arange(W, dtype=np.float32) / (W - 1) - 0.5)[None, :]
    ys = (np.arange(H, dtype=np.float32) / (H - 1) - 0.5)[:, None]
    grad = rng.uniform(0.05, 0.25)
    gfac = 1 + grad * (xs * lamp_side)  # brighter toward the lamp
    has_vig = rng.random() < 0.6
    vig = rng.uniform(0.0, 0.25) if has_vig else 0.0
    rad2 = (xs**2 + ys**2) / 0.5
    vfac = 1 - vig * rad2
    img = img * (gfac * vfac)[..., None]
    blur = rng.uniform(0.5, 1.5)
    img = cv2.GaussianBlur(img, (0, 0), blur)
    noise = rng.uniform(1, 4)
    img = img * 255 + rng.normal(0, noise, img.shape).astype(np.float32)
    rgb8 = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    bgr = np.ascontiguousarray(rgb8[..., ::-1])
    q = int(rng.integers(75, 96))
    T.update(
        dict(
            seed=seed,
            left_deg=left_deg,
            right_deg=right_deg,
            roll_deg=roll,
            elevation_deg=e_deg,
            cone_left_deg=cl,
            cone_right_deg=cr,
            width=W,
            height=H,
            aspect=aspect,
            table=table,
            wall=wall,
            heap_colour=heap_colour,
            gray_close=gray_close,
            shadow_side="left" if lamp_side > 0 else "right",
            lamp_side="right" if lamp_side > 0 else "left",
            oblique=oblique,
            loose_seeds=n_loose,
            vignette=round(vig, 4),
            jpeg_quality=q,
            apex_x=apex_xy[0],
            apex_y=apex_xy[1],
            left_toe_x=toeL_xy[0],
            left_toe_y=toeL_xy[1],
            right_toe_x=toeR_xy[0],
            right_toe_y=toeR_xy[1],
            base_left_x=baseL_xy[0],
            base_left_y=baseL_xy[1],
            base_right_x=baseR_xy[0],
            base_right_y=baseR_xy[1],
            h_over_r=h,
            dx_over_r=dx,
            px_per_r=s,
            heap_span_frac=f,
            grain_len_px=Lmean,
            n_grains=int(n_g),
            heap_gray=heap_gray_meas,
            table_gray=table_gray_meas,
            light_alt_deg=math.degrees(alt),
            shadow_darkness=shadow_dark,
            penumbra_px=penumbra,
            light_gradient=grad,
            blur_sigma=blur,
            noise_sigma=noise,
            table_rgb=[round(float(v), 4) for v in table_rgb],
            heap_rgb=[round(float(v), 4) for v in heap_rgb],
            table_back_edge_y_unrolled=y_back - pad,
            table_front_edge_y_unrolled=y_front - pad,
        )
    )
    T["_jpeg_q"] = q
    return bgr, T


# ----------------------------------------------------------------------------- CLI
CSV_COLS = [
    "file",
    "seed",
    "left_deg",
    "right_deg",
    "roll_deg",
    "elevation_deg",
    "cone_left_deg",
    "cone_right_deg",
    "width",
    "height",
    "table",
    "wall",
    "heap_colour",
    "gray_close",
    "shadow_side",
    "oblique",
    "loose_seeds",
    "vignette",
    "jpeg_quality",
    "apex_x",
    "apex_y",
    "left_toe_x",
    "left_toe_y",
    "right_toe_x",
    "right_toe_y",
    "base_left_x",
    "base_left_y",
    "base_right_x",
    "base_right_y",
    "h_over_r",
    "dx_over_r",
    "px_per_r",
    "grain_len_px",
    "shadow_darkness",
    "penumbra_px",
    "blur_sigma",
    "noise_sigma",
    "light_gradient",
    "lamp_side",
    "aspect",
    "heap_gray",
    "table_gray",
    "light_alt_deg",
]


def _jpeg(bgr, quality):
    """The picture as a camera would save it (JPEG at ``quality``), decoded."""
    ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    return buf.tobytes(), cv2.imdecode(buf, cv2.IMREAD_COLOR)


def _work(args):
    """Draw scene ``seed``; write it to ``outdir`` (with its truth) or, where ``outdir`` is
    None, measure it with :func:`reposekit.measure` and return the truth with the reading."""
    seed, outdir = args
    cv2.setNumThreads(1)
    bgr, T = make_scene(seed)
    fn = f"scene_{seed:04d}.jpg"
    data, img = _jpeg(bgr, T.pop("_jpeg_q"))
    T["file"] = fn
    if outdir is not None:
        with open(os.path.join(outdir, fn), "wb") as fh:
            fh.write(data)
        return T
    from reposekit.imaging import measure

    m = measure(np.ascontiguousarray(img[:, :, ::-1]))
    T.update(ok=m.ok, error=m.error, measured_left=m.left_deg, measured_right=m.right_deg,
             se_left=m.left_se_deg, se_right=m.right_se_deg)
    return T


def _summary(rows):
    """Figures of the readings: measured share, flank errors against the cone's tangent
    lines, flanks over 1 and 2 deg with ``ok: true``, the worst antisymmetric part (left
    error - right error) / 2 where both flanks were measured, standard errors' honesty,
    refusals."""
    from collections import Counter

    err, z = [], []
    for r in rows:
        for side in ("left", "right"):
            got = r.get(f"measured_{side}")
            if r["ok"] and got is not None:
                err.append((got - r[f"{side}_deg"], r["seed"], side))
                z.append(err[-1][0] / r[f"se_{side}"])
    e = np.abs([x[0] for x in err])
    z = np.asarray(z)
    # (left error - right error) / 2 where both flanks were measured: a tilted base's sign
    both = [r for r in rows if r["ok"] and r.get("measured_left") is not None
            and r.get("measured_right") is not None]
    anti = [((r["measured_left"] - r["left_deg"]) - (r["measured_right"] - r["right_deg"])) / 2
            for r in both]
    worst = int(np.argmax(np.abs(anti))) if anti else None
    return {
        "scenes": len(rows),
        "measured": sum(r["ok"] for r in rows),
        "flank_error_mean_deg": float(e.mean()) if e.size else None,
        "flank_error_worst_deg": float(e.max()) if e.size else None,
        "over_1deg": [[s, side, round(d, 3)] for d, s, side in err if abs(d) > 1.0],
        "over_2deg": [[s, side, round(d, 3)] for d, s, side in err if abs(d) > 2.0],
        "antisymmetric_worst_deg": float(abs(anti[worst])) if anti else None,
        "antisymmetric_seed": both[worst]["seed"] if anti else None,
        "error_over_se_rms": float(np.sqrt(np.mean(z * z))) if z.size else None,
        "within_2se_share": float(np.mean(np.abs(z) <= 2.0)) if z.size else None,
        "refused": Counter(str(r["error"]).split(" (read as")[0][:90] for r in rows
                           if not r["ok"]).most_common(),
    }


def check_tangents(n: int = 200, seed: int = 1) -> dict:
    """Worst error (deg) of :func:`flank_angles` against atan(h / r) for upright and leaning
    cones seen level (e = 0), and against the brute-force hull of :func:`flank_angles_numeric`
    for cameras 0-20 deg above the table: ``n`` random cones."""
    rng = np.random.default_rng(seed)
    level = hull = 0.0
    for _ in range(n):
        h = math.tan(math.radians(rng.uniform(20, 45)))
        dx = rng.uniform(-0.15, 0.15)
        left, right, _, _ = flank_angles(dx, h, 0.0)
        level = max(level, abs(left - math.degrees(math.atan(h / (1 + dx)))),
                    abs(right - math.degrees(math.atan(h / (1 - dx)))))
        e = math.radians(rng.uniform(0, 20))
        left, right, _, _ = flank_angles(dx, h, e)
        left_n, right_n = flank_angles_numeric(dx, h, e)
        hull = max(hull, abs(left - left_n), abs(right - right_n))
    return {"level_vs_atan_deg": level, "vs_brute_force_hull_deg": hull}


def parse_seeds(sp):
    out = []
    for part in sp.split(","):
        if "-" in part:
            a, b = part.split("-")
            out += list(range(int(a), int(b) + 1))
        else:
            out.append(int(part))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="0-119")
    ap.add_argument("--out", default=None,
                    help="write the pictures (JPEG) and truth.csv / truth.json here instead "
                         "of measuring them")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--check", action="store_true",
                    help="check the truth's tangent angles (exact forms, brute-force hull)")
    a = ap.parse_args()
    if a.check:
        json.dump(check_tangents(), sys.stdout, indent=1)
        print()
        return
    seeds = parse_seeds(a.seeds)
    t0 = time.time()
    if a.out:
        os.makedirs(a.out, exist_ok=True)
    jobs = [(sd, a.out) for sd in seeds]
    if a.jobs > 1:
        from multiprocessing import Pool

        with Pool(a.jobs) as p:
            rows = p.map(_work, jobs, chunksize=1)
    else:
        rows = [_work(j) for j in jobs]
    if a.out:
        with open(os.path.join(a.out, "truth.csv"), "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=CSV_COLS, extrasaction="ignore")
            w.writeheader()
            for r in rows:
                w.writerow({k: (round(v, 6) if isinstance(v, float) else v) for k, v in r.items()})
        with open(os.path.join(a.out, "truth.json"), "w") as fh:
            json.dump(rows, fh, indent=1)
        print(f"wrote {len(rows)} images in {time.time() - t0:.1f} s")
        return
    import reposekit

    out = {"seeds": a.seeds, **_summary(rows), "seconds": round(time.time() - t0, 1),
           "versions": {"reposekit": reposekit.__version__, "numpy": np.__version__,
                        "opencv": cv2.__version__}}
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
