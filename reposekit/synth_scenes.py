"""Photo-like scenes of a heap on a bench, drawn from a 3-D model (independent of :mod:`synth`).

:mod:`reposekit.synth` draws a heap's side view in the image plane. This module
starts from the objects instead: a cone of seeds standing on a table top, a wall
behind it, the table's front face and a cloth or floor below, a lamp at one side
casting the heap's shadow on the table, and a camera some degrees above the table
(orthographic projection, rolled about its axis). Everything the image shows is the
projection of that scene, so the truth is geometric, not drawn:

* the silhouette of a solid cone is the convex hull of its projected apex and its
  projected footprint (an ellipse of semi-axes ``r`` and ``r sin e`` for a camera
  ``e`` degrees above the table); its flanks are the two tangent lines from the apex
  to that ellipse, touching it at the **toes**. The truth angles are those tangent
  lines' angles to the table direction in the image (what a photo can show; see
  :func:`reposekit.imaging.perspective.cone_angle_from_silhouette` for the cone's
  own angle);
* the shadow on the table is the convex hull of the footprint and the apex's shadow
  point, seen through the same camera: flat, thin, attached at the base, darker
  than the table and of its colour and texture.

Every random choice comes from ``seed``. :func:`random_scene` draws the parameters
of the test sets (``"shadow"``: a near-level camera and a cast shadow; ``"bench"``:
cameras up to 20 degrees above the table, heaps close in gray to the table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from .synth_outline import outline_tilt

__all__ = ["Scene", "scene_photo", "random_scene", "turn_camera", "ellipse_tangents",
           "OUTLINE_WINDOW", "TABLES", "SEEDS"]

#: Heights of a flank (fractions from toe to apex) its drawn outline is fitted over, for
#: ``truth["left_outline_deg"]`` and ``["right_outline_deg"]``: the reading's window for a
#: heap standing on a bench's level edges (``FIT_RANGE["straight flank"]`` of
#: :mod:`reposekit.imaging.pipeline`).
OUTLINE_WINDOW = (0.06, 0.9)

#: Table finishes: BGR colour of the top and whether it has wood grain.
TABLES = {
    "oak": ((92, 146, 190), True), "walnut": ((58, 88, 122), True),
    "pine": ((120, 180, 215), True), "white plastic": ((205, 208, 210), False),
    "grey plastic": ((150, 150, 148), False), "green mat": ((95, 140, 80), False),
}
#: Seed colours (BGR).
SEEDS = {
    "pepper": ((120, 175, 200), "cream"), "rape": ((40, 45, 60), "black"),
    "wheat": ((80, 140, 185), "tan"), "soy": ((130, 195, 215), "pale"),
    "lentil": ((70, 120, 150), "brown"), "mung": ((60, 130, 95), "green"),
}


@dataclass
class Scene:
    """A generated scene: ``image`` (BGR uint8, the decoded JPEG when one was made),
    ``jpeg`` (bytes or None) and ``truth`` (angles, roll, camera, geometry in pixels)."""

    image: np.ndarray
    jpeg: bytes | None
    truth: dict = field(default_factory=dict)


def ellipse_tangents(px: float, py: float, a: float, b: float) -> tuple[tuple, tuple]:
    """Points where the two tangents from ``(px, py)`` touch the ellipse x²/a² + y²/b² = 1.

    Returns ``(left, right)`` (smaller x first). The point must lie outside the ellipse.
    """
    p, q = px / a, py / b
    r = math.hypot(p, q)
    if r <= 1.0:
        raise ValueError("the point lies inside the ellipse: no tangent")
    d, k = math.atan2(q, p), math.acos(1.0 / r)
    pts = sorted([(a * math.cos(t), b * math.sin(t)) for t in (d - k, d + k)])
    return pts[0], pts[1]


def _noise(rng, shape, sigma):
    """Smooth unit-variance random field."""
    f = cv2.GaussianBlur(rng.standard_normal(shape).astype(np.float32), (0, 0), sigma)
    return f / (f.std() + 1e-6)


def _sample(field_, x, y):
    """Sample a field (defined on a grid) at pixel coordinates about its centre (mirrored
    beyond its edges, so it stays continuous)."""
    h, w = field_.shape
    return cv2.remap(field_, (x + w / 2).astype(np.float32), (y + h / 2).astype(np.float32),
                     cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)


def _tiles(x, w, size, ce, rng, grout=0.72, spread=0.03):
    """Brightness of a tiled wall (1 on a tile's mean) at scene coordinates ``x`` (along
    the table) and ``w`` (up from the wall's foot): square tiles ``size`` pixels across,
    ``ce`` (the cosine of the camera's elevation) foreshortening their height, each
    ``spread`` brighter or darker than the next, between grout lines ``grout`` as bright
    and 4 % of a tile wide (at least 1.2 px; their coverage of each pixel drawn)."""
    u, v = x / size, w / (size * ce)
    width = max(1.2, 0.04 * size)
    cover = np.maximum(*(np.clip(width / 2 + 0.5 - np.abs(t - np.round(t)) * d, 0.0, 1.0)
                         for t, d in ((u, size), (v, size * ce))))
    iu, iv = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    n = 4096
    shade = 1.0 + spread * rng.standard_normal(n).astype(np.float32)
    tile = shade[(iu * 7919 + iv * 104729) % n]
    return tile * (1.0 - cover) + grout * cover


def _in_hull(x, w, ax, aw, a, b):
    """Inside the convex hull of the point (ax, aw) and the ellipse (a, b) at the origin."""
    inside = (x / a) ** 2 + (w / b) ** 2 <= 1.0
    (lx, lw), (rx, rw) = ellipse_tangents(ax, aw, a, b)
    tri = np.ones_like(inside)
    for (x0, w0), (x1, w1) in (((ax, aw), (lx, lw)), ((lx, lw), (rx, rw)), ((rx, rw), (ax, aw))):
        # Same side of each edge as the centroid.
        cx, cw = (ax + lx + rx) / 3, (aw + lw + rw) / 3
        s = (x1 - x0) * (w - w0) - (w1 - w0) * (x - x0)
        sc = (x1 - x0) * (cw - w0) - (w1 - w0) * (cx - x0)
        tri &= s * sc >= 0
    return inside | tri


def scene_photo(*, width: int = 640, aspect: float = 4 / 3, cone_deg: float = 32.0,
                skew: float = 0.0, radius_frac: float = 0.2, elevation_deg: float = 5.0,
                roll_deg: float = 0.0, heap_x_frac: float = 0.0, table: str = "oak",
                seeds: str = "pepper", seed_gain: float = 1.0, below: str = "dark cloth",
                front_depth: float = 1.6, back_depth: float = 2.5, face_frac: float = 0.06,
                horizon_frac: float = 0.62, wall_tone: float = 215.0, wall: str = "paint",
                tile_frac: float = 0.05,
                light_side: str = "left", light_gradient: float = 0.25,
                shadow: bool = True, shadow_elev_deg: float = 35.0,
                shadow_az_deg: float = 0.0, shadow_dark: float = 0.4,
                shadow_soft_px: float = 2.0, grain_frac: float = 0.012, noise: float = 3.0,
                blur: float = 0.7, jpeg_quality: int | None = 88, supersample: int = 2,
                box: str | None = None, loose_seeds: int = 0, tube: str | None = None,
                tube_gap: float = 0.02, seed: int = 0) -> Scene:
    """Render one bench scene with a heap of seeds (see the module notes).

    Parameters
    ----------
    width, aspect : image size in pixels (height = width / aspect).
    cone_deg : slope of the cone's generators (its angle of repose).
    skew : apex offset along the table as a fraction of the footprint radius (an
        oblique cone: left and right flanks then differ).
    radius_frac : footprint radius as a fraction of the image width.
    elevation_deg : camera above the table plane (0: level, table top edge-on).
    roll_deg : camera roll (positive: the table descends to the right on screen).
    heap_x_frac : heap centre offset from the image centre (fraction of the width).
    table, seeds : keys of :data:`TABLES`, :data:`SEEDS`.
    seed_gain : brightness factor of the seeds (1: their catalogue colour).
    below : ``"dark cloth"``, ``"check cloth"``, ``"stripe cloth"`` or ``"floor"``.
    front_depth, back_depth : table top in front of / behind the heap centre, in
        footprint radii (the band seen is ``(front + back) r sin e`` deep).
    face_frac : height of the table's front face (fraction of the image height).
    horizon_frac : image row (fraction of the height) of the heap's footprint centre.
    wall_tone : gray level of the wall.
    wall, tile_frac : ``"paint"`` (faintly blotchy) or ``"tiles"``: square tiles
        ``tile_frac`` of the width across, between darker grout lines.
    light_side : where the lamp stands (``"left"``: shadow to the right).
    light_gradient : brightness falling off across the scene away from the lamp.
    shadow : draw the heap's cast shadow on the table.
    shadow_elev_deg, shadow_az_deg : lamp elevation; shadow direction away from the
        table's long axis (positive: towards the back).
    shadow_dark : fraction of the light the shadow takes away.
    shadow_soft_px : penumbra width (Gaussian sigma, pixels).
    grain_frac : seed size as a fraction of the width.
    noise, blur, jpeg_quality : sensor noise (gray levels), optical blur (px), JPEG.
    supersample : rendering oversampling for anti-aliased edges.
    box : ``"left"`` or ``"right"``: a box's wall stands on the table at the apex, on that
        side, and the heap's half on that side is not there (a slope against a wall, as
        a box or pumping-plate test leaves it). The wall is seen edge-on, as deep as the
        footprint and higher than the apex; there is then no cast shadow, and the truth
        has only the other flank's angle.
    loose_seeds : seeds strewn on the table around the heap, as lifting a cylinder leaves
        them: on the table top and clear of the heap, most within a fifth of the
        footprint's radius of it, a few up to a radius out (drawn from their own random
        stream, so a scene without them is the same picture).
    tube, tube_gap : ``"left"`` or ``"right"``: the lifted cylinder stands upright on the
        table on that side of the heap, ``tube_gap`` of the width clear of its footprint
        (a tube 6 % of the width across, as high as a quarter of the picture, at the
        heap's depth); not drawn where it would reach the margins (``truth["tube_px"]``
        None).
    seed : int
    """
    if wall not in ("paint", "tiles"):
        raise ValueError(f"wall must be 'paint' or 'tiles', not {wall!r}")
    if tube not in (None, "left", "right"):
        raise ValueError(f"tube must be None, 'left' or 'right', not {tube!r}")
    if box not in (None, "left", "right"):
        raise ValueError(f"box must be None, 'left' or 'right', not {box!r}")
    shadow = shadow and box is None
    rng = np.random.default_rng(seed)
    W, H = int(width), int(round(width / aspect))
    ss = max(1, int(supersample))
    e = math.radians(elevation_deg)
    se, ce = math.sin(e), math.cos(e)
    r0 = radius_frac * W
    a_ell, b_ell = r0, max(r0 * se, 1e-3)
    h_cone = r0 * math.tan(math.radians(cone_deg))
    ax, aw = skew * r0, h_cone * ce
    (tlx, tlw), (trx, trw) = ellipse_tangents(ax, aw, a_ell, b_ell)
    left_true = math.degrees(math.atan2(aw - tlw, ax - tlx))
    right_true = math.degrees(math.atan2(aw - trw, trx - ax))
    grain = max(2.5, grain_frac * W)

    # Scene coordinates of every pixel (and of every supersample, for the outlines of
    # heap and shadow): x along the table, w up, origin at the projected footprint
    # centre; the camera roll turns them on screen.
    cx, cy = W / 2 + heap_x_frac * W, horizon_frac * H
    roll = math.radians(roll_deg)
    cr, sr = math.cos(roll), math.sin(roll)

    def coords(k):
        ys, xs = np.mgrid[0:H * k, 0:W * k].astype(np.float32)
        xs, ys = (xs + 0.5) / k - 0.5 - cx, (ys + 0.5) / k - 0.5 - cy
        return xs * cr + ys * sr, xs * sr - ys * cr

    def coverage(mask):  # supersampled mask -> fraction of each pixel covered
        m = mask.astype(np.float32)
        return cv2.resize(m, (W, H), interpolation=cv2.INTER_AREA) if ss > 1 else m

    def to_img(u, v):
        return cx + u * cr + v * sr, cy + u * sr - v * cr

    x, w = coords(1)
    xs_, ws_ = coords(ss)
    w_back, w_front = back_depth * r0 * se, -front_depth * r0 * se
    w_face = w_front - face_frac * H * ce
    tex = _noise(rng, (H // 2 + 8, W // 2 + 8), 1.5)
    fine = _noise(rng, (H + 8, W + 8), 0.7)

    def mix(img, layer, cov):
        return img + (layer - img) * cov[..., None]

    # Wall: lit from the lamp's side, a faint blotchy paint.
    side = -1.0 if light_side == "left" else 1.0
    light = 1.0 - light_gradient * (0.5 + side * (x / W))  # brighter near the lamp
    wall_px = wall_tone * (1 + 0.02 * _sample(tex, x * 0.3, w * 0.3)) * light
    if wall == "tiles":  # (from a stream of its own: the rest of the scene is as without)
        wall_px = wall_px * _tiles(x, w - w_back, tile_frac * W, ce,
                                   np.random.default_rng([seed, 7]))
    img = wall_px[..., None] * np.array([0.97, 1.0, 1.03], np.float32)

    # Table top: in table coordinates X = x, Y = w / sin e (depth); wood grain runs along X.
    # Band boundaries are straight: a pixel's coverage is its signed distance + 1/2.
    base_bgr, woody = TABLES[table]
    base_bgr = np.array(base_bgr, np.float32)
    depth = w / max(se, 1e-3)
    if woody:
        warp = 2.5 * _sample(tex, x * 0.08, depth * 0.5)
        grain_f = 0.10 * np.sin(2 * np.pi * depth / (0.05 * W) + warp) \
            + 0.04 * _sample(fine, x * 0.15, depth * 2.0)
    else:
        grain_f = 0.015 * _sample(fine, x, w)
    table_tone = (1 + grain_f) * light
    below_back = np.clip(w_back - w + 0.5, 0, 1)
    below_front = np.clip(w_front - w + 0.5, 0, 1)
    below_face = np.clip(w_face - w + 0.5, 0, 1)
    top = below_back - below_front  # coverage of the table top
    img = mix(img, table_tone[..., None] * base_bgr, below_back)
    img = mix(img, (0.72 * table_tone)[..., None] * base_bgr, below_front)
    edge = np.clip(max(0.6, 0.003 * H) - np.abs(w - w_front) + 0.5, 0, 1)  # a worn edge
    img = mix(img, np.minimum(255, 1.15 * img), edge)
    if below == "dark cloth":
        cl = 28 + 6 * _sample(tex, x * 0.5, w * 0.5)
        layer = cl[..., None] * np.array([1.1, 1.0, 0.95], np.float32)
    elif below in ("check cloth", "stripe cloth"):
        period = 0.06 * W
        s1 = np.sin(2 * np.pi * x / period) > 0
        if below == "check cloth":
            s1 ^= np.sin(2 * np.pi * w / period) > 0
        c1, c2 = np.array([40, 40, 130], np.float32), np.array([200, 200, 205], np.float32)
        layer = np.where(s1[..., None], c1, c2) * light[..., None]
    else:  # a gray floor
        layer = (70 + 10 * _sample(tex, x * 0.2, w * 0.2))[..., None] * np.ones(3, np.float32)
    img = mix(img, layer, below_face)

    # The cast shadow: hull of the footprint and the apex's shadow point on the table.
    shadow_info = None  # (no shadow beyond the heap when the lamp is above the cone's slope)
    if shadow and se > 1e-3:
        length = h_cone / math.tan(math.radians(shadow_elev_deg))
        direc = -side  # away from the lamp
        az = math.radians(shadow_az_deg)
        sx, sy = ax + direc * length * math.cos(az), length * math.sin(az)
        s_img = (sx, sy * se)
        if (s_img[0] / a_ell) ** 2 + (s_img[1] / b_ell) ** 2 <= 1.0:
            shadow = False
    if shadow and se > 1e-3:
        sh = coverage(_in_hull(xs_, ws_, s_img[0], s_img[1], a_ell, b_ell)) * top
        if shadow_soft_px > 0:
            sh = cv2.GaussianBlur(sh, (0, 0), shadow_soft_px)
        img *= (1 - shadow_dark * sh)[..., None].astype(np.float32)
        shadow_info = {"tip_px": [float(v) for v in to_img(*s_img)], "length_px": length,
                       "side": "right" if direc > 0 else "left"}

    # The heap: hull of apex and footprint, its apex rounded by a circular fillet.
    heap = _in_hull(xs_, ws_, ax, aw, a_ell, b_ell)
    gamma = math.radians(180 - left_true - right_true)
    r_cap = 0.08 * (aw - min(tlw, trw)) * math.tan(gamma / 2)
    dist = r_cap / math.tan(gamma / 2)  # apex to the fillet's tangent points
    bis = math.radians(-90 + (left_true - right_true) / 2)
    cen = (ax + r_cap / math.sin(gamma / 2) * math.cos(bis),
           aw + r_cap / math.sin(gamma / 2) * math.sin(bis))
    lo_x = ax - dist * math.cos(math.radians(left_true))
    hi_x = ax + dist * math.cos(math.radians(right_true))
    cap = (xs_ > lo_x) & (xs_ < hi_x) & (ws_ > cen[1]) & (
        (xs_ - cen[0]) ** 2 + (ws_ - cen[1]) ** 2 > r_cap ** 2)
    heap = heap & ~cap
    if box is not None:
        # The half beyond the wall is not there; the wall itself: edge-on, as deep as the
        # footprint (its foot runs from the footprint's front to its back), above the apex.
        heap &= (xs_ <= ax) if box == "right" else (xs_ >= ax)
        t_wall = max(3.0, 0.012 * W)
        x_in, x_out = (ax, ax + t_wall) if box == "right" else (ax - t_wall, ax)
        wall_cov = coverage((xs_ >= x_in) & (xs_ <= x_out) & (ws_ >= -r0 * se)
                            & (ws_ <= 1.2 * h_cone * ce + r0 * se))
    heap = coverage(heap)
    del xs_, ws_
    seed_bgr = np.array(SEEDS[seeds][0], np.float32) * seed_gain
    mottle = _sample(_noise(rng, (H + 8, W + 8), max(0.6, grain / 3)), x, w)
    shade = 1 + 0.18 * np.tanh(-side * (x - ax) / r0)   # lit flank brighter
    seed_tone = (1 + 0.12 * mottle) * shade * light
    img = mix(img, seed_tone[..., None] * seed_bgr, heap)

    # Grains along the straight flanks, offset inward by the same distribution all along
    # (the visible edge stays parallel to the tangent line).
    canvas = np.clip(img, 0, 255).astype(np.uint8)
    grains_drawn = np.zeros((H, W), np.uint8)  # their coverage, for the outline's truth
    for (x0, w0), ang, sgn in (((tlx, tlw), left_true, 1), ((trx, trw), right_true, -1)):
        if box == ("left" if sgn > 0 else "right"):
            continue  # (that half is not there)
        t = math.radians(ang)
        dx, dw = sgn * math.cos(t), math.sin(t)
        n_in = (sgn * math.sin(t), -math.cos(t))  # into the heap
        length = (aw - w0 - 0.12 * (aw - w0)) / math.sin(t)
        for s in np.sort(rng.uniform(grain, length, int(length / (0.6 * grain)))):
            off = rng.uniform(0.15, 0.6) * grain
            gx, gw = x0 + s * dx + off * n_in[0], w0 + s * dw + off * n_in[1]
            px, py = to_img(gx, gw)
            tone = seed_bgr * float(rng.uniform(0.85, 1.1)) * (
                1 + 0.18 * math.tanh(-side * (gx - ax) / r0)) * (
                1.0 - light_gradient * (0.5 + side * gx / W))
            shape = ((int(round(px * 16)), int(round(py * 16))),
                     (int(0.5 * grain * 16), int(0.33 * grain * 16)),
                     float(rng.uniform(0, 180)), 0, 360)
            cv2.ellipse(canvas, *shape, tuple(float(c) for c in np.clip(tone, 0, 255)), -1,
                        cv2.LINE_AA, 4)
            cv2.ellipse(grains_drawn, *shape, 255, -1, cv2.LINE_AA, 4)
    outline = np.maximum(heap, grains_drawn.astype(np.float32) / 255)
    toes_img = [to_img(tlx, tlw), to_img(trx, trw)]
    apex_img = to_img(ax, aw)
    drawn = {side_: None if box == side_ else true_ + outline_tilt(
        outline, toe, apex_img, toes_img[1 - k], grain, OUTLINE_WINDOW)
        for k, (side_, true_, toe) in enumerate(
            (("left", left_true, toes_img[0]), ("right", right_true, toes_img[1])))}
    del grains_drawn
    _strew_seeds(canvas, int(loose_seeds), np.random.default_rng([seed, 7]), heap, top,
                 to_img, r0, se, grain, seed_bgr, side, light_gradient, W)
    tube_px = None
    if tube is not None:
        tube_px = _stand_tube(canvas, tube, tube_gap, to_img, r0, se, h_cone, W, H,
                              side, light_gradient)
    img = canvas.astype(np.float32)
    if box is not None:  # a gray board, lit like the rest
        img = mix(img, (105.0 * light)[..., None] * np.array([1.0, 1.0, 1.02], np.float32),
                  wall_cov)
    if blur > 0.2:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img += rng.standard_normal(img.shape, dtype=np.float32) * noise
    image = np.clip(img, 0, 255).astype(np.uint8)
    jpeg = None
    if jpeg_quality is not None:
        ok, buf = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        jpeg = buf.tobytes()
        image = cv2.imdecode(buf, cv2.IMREAD_COLOR)

    truth = {
        "left_deg": left_true, "right_deg": right_true, "roll_deg": roll_deg,
        "left_outline_deg": drawn["left"], "right_outline_deg": drawn["right"],
        "elevation_deg": elevation_deg, "cone_deg": cone_deg, "skew": skew,
        "toes_px": [list(map(float, to_img(tlx, tlw))), list(map(float, to_img(trx, trw)))],
        "apex_px": list(map(float, to_img(ax, aw))),
        "footprint_center_px": [float(cx), float(cy)],
        "table_back_px": [list(map(float, to_img(u, w_back))) for u in (-W, W)],
        "table_front_px": [list(map(float, to_img(u, w_front))) for u in (-W, W)],
        "shadow": shadow_info, "table": table, "seeds": seeds, "below": below,
        "tube_px": tube_px,
        "width": W, "height": H, "grain_px": grain, "seed": seed, "box": box,
    }
    if box is not None:
        truth[f"{box}_deg"] = None
        truth["box_px"] = [list(map(float, to_img(x, w))) for x, w in (
            (x_in, -r0 * se), (x_out, 1.2 * h_cone * ce + r0 * se))]
    return Scene(image, jpeg, truth)


def _stand_tube(canvas, where, gap, to_img, r0, se, h_cone, W, H, side, light_gradient):
    """Draw an upright tube on the table beside the footprint (radius ``r0``) on side
    ``where``, ``gap`` of the width clear of it; its outline in image pixels, or None where
    it would reach the margin strips (12 % of the width from either side)."""
    d = 0.06 * W
    sgn = -1.0 if where == "left" else 1.0
    xc = sgn * (r0 + gap * W + d / 2)
    height = max(0.25 * H, 1.2 * h_cone)
    corners = [to_img(xc + u, w) for u, w in ((-d / 2, -0.5 * d * se), (d / 2, -0.5 * d * se),
                                               (d / 2, height), (-d / 2, height))]
    xs = [c[0] for c in corners]
    if min(xs) < 0.13 * W or max(xs) > 0.87 * W or min(c[1] for c in corners) < 0.02 * H:
        return None
    mask = np.zeros(canvas.shape[:2], np.uint8)
    cv2.fillPoly(mask, [np.round(np.array(corners) * 16).astype(np.int32)], 255,
                 cv2.LINE_AA, 4)
    yy, xx = np.nonzero(mask)
    # (a matt gray tube, lit from the lamp's side: brightest off its axis towards the lamp)
    xm = 0.5 * (corners[0][0] + corners[1][0])
    t = np.clip((xx - xm) / (d / 2), -1, 1)
    tone = 150.0 * (0.75 + 0.35 * np.cos(0.5 * np.pi * (t + 0.4 * side))) * (
        1.0 - light_gradient * (0.5 + side * (xx - W / 2) / W))
    a = mask[yy, xx, None] / 255.0
    col = tone[:, None] * np.array([1.0, 1.02, 1.05])
    canvas[yy, xx] = np.clip(canvas[yy, xx] * (1 - a) + col * a, 0, 255).astype(np.uint8)
    return [[float(x), float(y)] for x, y in corners]


def _strew_seeds(canvas, n, rng, heap, top, to_img, r0, se, grain, seed_bgr, side,
                 light_gradient, W) -> None:
    """Draw ``n`` loose seeds on the table top around the footprint (radius ``r0``, seen at
    elevation sine ``se``), each where neither the heap (coverage ``heap``) stands nor the
    table top (``top``) ends."""
    H = canvas.shape[0]
    drawn = tries = 0
    while drawn < n and tries < 50 * max(n, 1):
        tries += 1
        phi = rng.uniform(0, 2 * math.pi)
        out = rng.exponential(0.07) if rng.random() < 0.8 else rng.uniform(0.1, 1.0)
        gx, gy = (1 + out) * r0 * math.cos(phi), (1 + out) * r0 * math.sin(phi)
        px, py = to_img(gx, gy * se)
        i, j = int(round(py)), int(round(px))
        if not (0 <= i < H and 0 <= j < W) or heap[i, j] > 0 or top[i, j] < 1:
            continue
        g = int(math.ceil(0.6 * grain))
        if gy > 0 and heap[max(0, i - g):i + g + 1, max(0, j - g):j + g + 1].max() > 0:
            continue  # (behind the heap, where it would hide part of the seed)
        tone = seed_bgr * float(rng.uniform(0.85, 1.1)) * (1.0 - light_gradient * (
            0.5 + side * gx / W))
        cv2.ellipse(canvas, (int(round(px * 16)), int(round(py * 16))),
                    (int(0.5 * grain * 16), int(0.33 * grain * 16)),
                    float(rng.uniform(0, 180)), 0, 360,
                    tuple(float(c) for c in np.clip(tone, 0, 255)), -1, cv2.LINE_AA, 4)
        drawn += 1


def turn_camera(scene: Scene, yaw_deg: float, focal: float = 0.9) -> Scene:
    """``scene`` seen by a camera turned ``yaw_deg`` about the vertical (either way).

    The picture is mapped by the homography of a pinhole camera of focal length ``focal``
    times the width rotated about its centre, re-centred (the heap stays where it was) and
    cut to the same size (its corners filled by reflection). The scene itself is drawn
    orthographically, so this stands in for a perspective view's one effect that matters
    for reading the level: the table's edges, straight still, converge towards a vanishing
    point to one side, and the level at the heap is no single edge's. The truth follows the
    mapping: toes, apex, the table's edges (and a box's or tube's outline) are mapped,
    ``roll_deg`` is the level's tilt at the footprint's centre (the mapped table direction
    there) and the flank angles are the mapped tangent lines' angles to it. No JPEG is kept
    (``jpeg`` None): the picture was decoded and resampled.
    """
    img = scene.image
    h, w = img.shape[:2]
    f = focal * w
    k = np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1.0]])
    a = math.radians(yaw_deg)
    turn = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    hom = k @ turn @ np.linalg.inv(k)
    c = hom @ np.array([w / 2, h / 2, 1.0])
    hom = np.array([[1, 0, w / 2 - c[0] / c[2]], [0, 1, h / 2 - c[1] / c[2]], [0, 0, 1]]) @ hom
    out = cv2.warpPerspective(img, hom, (w, h), flags=cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_REFLECT)

    def mapped(p):
        q = hom @ np.array([p[0], p[1], 1.0])
        return [float(q[0] / q[2]), float(q[1] / q[2])]

    def tilt(p, q):  # deg, y down: positive descending to the right
        return math.degrees(math.atan2(q[1] - p[1], q[0] - p[0]))

    t = dict(scene.truth)
    centre, roll = t["footprint_center_px"], math.radians(t["roll_deg"])
    ahead = (centre[0] + 50 * math.cos(roll), centre[1] + 50 * math.sin(roll))
    level = tilt(mapped(centre), mapped(ahead))
    toes = [mapped(p) for p in t["toes_px"]]
    apex = mapped(t["apex_px"])
    turned = {"left": level - tilt(toes[0], apex), "right": tilt(apex, toes[1]) - level}
    for side, angle in turned.items():
        if t.get(f"{side}_deg") is not None:
            # The drawn outline keeps its small tilt from the tangent line (to first order).
            t[f"{side}_outline_deg"] += angle - t[f"{side}_deg"]
            t[f"{side}_deg"] = angle
    t.update(roll_deg=level, toes_px=toes, apex_px=apex,
             footprint_center_px=mapped(centre), yaw_deg=float(yaw_deg), focal=float(focal),
             table_back_px=[mapped(p) for p in t["table_back_px"]],
             table_front_px=[mapped(p) for p in t["table_front_px"]])
    for key in ("box_px", "tube_px"):
        if t.get(key) is not None:
            t[key] = [mapped(p) for p in t[key]]
    return Scene(out, None, t)


def random_scene(seed: int, kind: str = "bench", *, width: int = 800) -> dict:
    """Parameters of :func:`scene_photo` for the test sets, drawn from ``seed``.

    ``"shadow"``: a camera 2-10 deg above the table, a cast shadow of varied length,
    darkness and softness on either side, roll up to 3 deg in half the scenes.
    ``"bench"``: cameras 0-20 deg above the table, tables of wood or plastic, a dark,
    checked or striped cloth or a floor below, seeds whose gray level is within 15 %
    of the table's, shadows in half the scenes.
    """
    rng = np.random.default_rng(seed)
    tables, seeds_ = list(TABLES), list(SEEDS)
    table = tables[int(rng.integers(len(tables)))]
    seed_name = seeds_[int(rng.integers(len(seeds_)))]
    if kind == "shadow":
        elev = float(rng.uniform(2.0, 10.0))
        roll = float(rng.uniform(-3, 3)) if rng.random() < 0.5 else 0.0
        shadow, gain = True, float(rng.uniform(0.6, 1.4))
        below = str(rng.choice(["dark cloth", "floor"]))
        cone = float(rng.uniform(24, 40))
    elif kind == "bench":
        elev = float(rng.uniform(0.0, 20.0))
        roll = float(rng.uniform(-2, 2))
        shadow = bool(rng.random() < 0.5)
        below = str(rng.choice(["dark cloth", "check cloth", "stripe cloth", "floor"]))
        cone = float(rng.uniform(max(28.0, elev + 12.0), 40.0))
        # Seeds of nearly the table's gray level (their hue differs).
        t_gray = float(np.dot(TABLES[table][0], [0.114, 0.587, 0.299]))
        s_gray = float(np.dot(SEEDS[seed_name][0], [0.114, 0.587, 0.299]))
        gain = t_gray / s_gray * float(rng.uniform(0.85, 1.15))
    else:
        raise ValueError(f"kind must be 'shadow' or 'bench', not {kind!r}")
    radius, heap_x = float(rng.uniform(0.2, 0.27)), float(rng.uniform(-0.03, 0.03))
    # The lamp below the cone's slope (else there is no shadow beyond the heap) and high
    # enough that the shadow's tip stays 12 % of the width inside the frame (a smaller
    # heap where it would not).
    while True:
        room = (0.5 - 0.12 - abs(heap_x)) / radius - 0.15
        lamp_min = math.degrees(math.atan(math.tan(math.radians(cone)) / room))
        if lamp_min < 0.7 * cone or not shadow:
            break
        radius *= 0.95
    lamp = float(rng.uniform(min(max(0.45 * cone, lamp_min), 0.85 * cone), 0.85 * cone))
    shadow = shadow and lamp_min < 0.85 * cone
    return {
        "width": width, "aspect": float(rng.choice([4 / 3, 3 / 2])),
        "cone_deg": cone, "skew": float(rng.uniform(-0.15, 0.15)),
        "radius_frac": radius, "elevation_deg": elev,
        "roll_deg": roll, "heap_x_frac": heap_x,
        "table": table, "seeds": seed_name, "seed_gain": gain, "below": below,
        "front_depth": float(rng.uniform(1.2, 2.5)), "back_depth": float(rng.uniform(1.5, 4.0)),
        "face_frac": float(rng.uniform(0.03, 0.08)),
        "horizon_frac": float(rng.uniform(0.58, 0.68)),
        "wall_tone": float(rng.uniform(175, 235)),
        "light_side": str(rng.choice(["left", "right"])),
        "light_gradient": float(rng.uniform(0.05, 0.35)),
        "shadow": shadow, "shadow_elev_deg": lamp,
        "shadow_az_deg": float(rng.uniform(-35, 35)),
        "shadow_dark": float(rng.uniform(0.2, 0.6)),
        "shadow_soft_px": float(rng.uniform(0.5, 5.0)),
        "grain_frac": float(rng.uniform(0.005, 0.009)),
        "noise": float(rng.uniform(1.5, 5.0)), "blur": float(rng.uniform(0.4, 1.2)),
        "jpeg_quality": int(rng.integers(70, 96)), "seed": int(seed),
    }
