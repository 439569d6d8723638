"""Reading a bench scene: level edges, classes, the heap, its cast shadow.

A photo of a heap on a bench shows horizontal bands: the wall (background), the
table top (the support surface, a band when the camera is above the table), the
table's front face and a cloth or floor below (below-support). Away from the heap,
at the left and right margins, each band is seen undisturbed. Two things follow:

* **level edges**: a band boundary found in both margin strips is a long straight
  edge spanning the image. Table edges are level, so such an edge is a level
  reference: its tilt is the camera's roll;
* **background model**: carrying each margin's colour along the level direction
  into the middle of the picture (blended linearly from left to right, and scaled
  by the light's own field where a lamp or a lens lights the middle otherwise)
  predicts what the scene would look like without the heap. The heap is what differs from
  that prediction; a **cast shadow** differs only by being darker (the same
  colour and texture: its colour ratios to the prediction are equal in all three
  channels), so it is told apart and cut away.

The margins must show the bands undisturbed: the heap and its shadow do not reach
the outer 12 % of the width on both sides (:data:`STRIP`), or, read again in narrower
strips, the outer 6 % (:data:`NARROW_STRIP`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

__all__ = ["LevelEdge", "LevelLines", "level_edges", "level_roll", "level_lines",
           "SceneClasses", "segment_scene",
           "refine_profile", "edge_step", "STRIP", "NARROW_STRIP", "MIN_COLOUR_STEP"]

#: Margin strips (fractions of the width) where the bands are read undisturbed.
STRIP = ((0.02, 0.12), (0.88, 0.98))

#: Narrower strips nearer the picture's sides, where the heap or its shadow reaches into
#: :data:`STRIP` (a heap framed wide, a lamp low beside it).
NARROW_STRIP = ((0.01, 0.06), (0.94, 0.99))

#: Most roughness a cast shadow keeps for its light: over the model's, divided by the
#: shadow's darkening ``k``. A shadow dims the table's texture with its light, its noise at
#: most staying as it was, so that this stays under ``1 / k``: under 4 for shadows down to a
#: quarter of the table's light (1.4 on median and 2.8 at the 99th percentile over the
#: shadows of the generated shadow scenes 0-59). The shaded side of
#: a dark heap of the table's hue (brown seeds on wood, lit from one side: independent scene
#: 1063) is dark and of the table's colour too, but keeps its grains' contrast as its light
#: falls: 4-8 there, where it was taken for the shadow and cut from the heap.
SHADOW_MAX_TEXTURE = 4.0

#: Most roughness, over the model's and divided by its brightening, of a patch of the table
#: lit more than the margins' line carries: the light scales the texture it falls on.
LIT_MAX_TEXTURE = 1.25

#: Least unit of the chromaticity distance in the contour's evidence (the margins' own
#: scatter of it is added): on a gray table, whose chromaticity hardly scatters, a faint
#: tint must not count as much as the heap's.
CHROMA_FLOOR = 0.004

#: Least step of the colour-and-hue evidence (``SceneClasses.colour_evidence``) across an
#: outline for the heap to be told there by more than its texture.
MIN_COLOUR_STEP = 4.0

#: Levels either side of an edge are read this many pixels clear of it (the nearest sample
#: 3 px above the crossing and 2 px below it).
_GAP = 2

#: Least departure of the light from the margins' straight line (a share of the
#: brightness) that :func:`_illumination_gain` corrects, and the most. A lens's fall-off
#: of 8 % to the corners departs by about 3 %, which on a smooth wall (a gray level or two
#: of noise) is more than the evidence's unit, so the least is 1.5 % (it was 4 %: 419 of
#: 420 generated scenes without uneven light stay under 3.3 %, and their figures hardly
#: move when corrected); a fall-off of 30 % gives up to 17 %, a lamp's pool twice as
#: bright at its centre as far from it 26 %; photos of a deposit filling the margins
#: (which the band model does not describe) 34-52 %, the field taking in the heap.
GAIN_MIN, GAIN_MAX = 0.015, 0.3

#: Share of a margin strip's pixels, row by row, whose departure from the model the
#: background shows by itself (:func:`_pattern_floor`), and how much more a pixel between
#: the strips must depart to differ from the bands.
PATTERN_SHARE, PATTERN_RAISE = 0.05, 1.25

#: Most rows between the two sides of a thin line across a band (:func:`_line_sides`):
#: the steps of a line 1-3 px wide are found 4-5 rows apart (the step's own reach is two
#: rows either side).
LINE_WIDTH = 8

#: Rows either side a soft step is read between (:func:`_side_steps`): a band boundary
#: spread over a dozen rows, out of focus, steps by a fraction of its change over the five
#: rows the sharp reading spans.
SOFT_HALF = 6

#: Gray level (of 255) from which a pixel, in every channel, counts as overexposed.
SATURATED = 245.0


@dataclass
class LevelEdge:
    """A band boundary seen in both margin strips (working-image pixels).

    ``y_left`` / ``y_right`` are its rows at the strip centres ``x_left`` / ``x_right``;
    ``contrast`` the colour step across it (gray levels); ``roll_deg`` its tilt
    (positive: descending to the right on screen). ``line``: a thin line across a band
    (the grout between rows of tiles), level like a band boundary but bounding no band.
    """

    y_left: float
    y_right: float
    x_left: float
    x_right: float
    contrast: float
    roll_deg: float
    line: bool = False

    def y_at(self, x):
        t = (np.asarray(x, float) - self.x_left) / (self.x_right - self.x_left)
        return self.y_left + t * (self.y_right - self.y_left)


@dataclass(frozen=True)
class LevelLines:
    """The level direction across a picture: through each row ``y0`` of column ``x0`` runs
    the line ``y = y0 + (x - x0) * (a + b * y0)``.

    ``b = 0``: the table's edges are parallel (a camera square to the table, only rolled),
    one slope ``a`` everywhere. ``b != 0``: they converge to a vanishing point, as a camera
    turned about the vertical sees them (their slope changes in proportion to the row), and
    the level at the heap is the slope at its toes. ``spread_deg`` is how much the edges'
    tilts differ across the picture.
    """

    x0: float
    a: float
    b: float = 0.0
    spread_deg: float = 0.0

    @property
    def parallel(self) -> bool:
        return self.b == 0.0

    def slope_at(self, x, y):
        """Slope (dy/dx) of the level line through image point(s) ``(x, y)``."""
        dx = np.asarray(x, float) - self.x0
        y0 = (np.asarray(y, float) - self.a * dx) / (1.0 + self.b * dx)
        return self.a + self.b * y0

    def roll_at(self, x, y) -> float:
        """Tilt (deg; positive: descending to the right) of the level line through ``(x, y)``."""
        return float(np.degrees(np.arctan(self.slope_at(float(x), float(y)))))


def _unclipped_ratio(sm: np.ndarray, flat: np.ndarray, other: np.ndarray, between,
                     centres, left: bool) -> np.ndarray | None:
    """Colour of an overexposed margin strip over the other strip's, in its rows ``flat``
    (a wall beside a window, clipped at white there): what the straight line the model
    draws from the other strip through the unsaturated pixels of those rows reaches at it.

    ``sm`` is the picture (H x W x channels), ``other`` the other strip's colour (rows x
    channels), ``between`` the columns between the strips, ``centres`` the strips' centre
    columns and ``left`` whether the clipped strip is the left one. Each pixel of the half
    nearer the clipped strip, in each channel not saturated, gives the value that the line
    through it and the other strip's reaches at the clipped strip's centre; the median over
    each row, then over the rows, is taken (the heap is a minority of a row or of the rows).
    Per channel, between 1 and 3; None where fewer than a fifth of the rows (or 3) keep
    enough such pixels to say.
    """
    xl, xr = centres
    cols = np.arange(*between)
    t = (cols - xl) / (xr - xl)        # 0 at the left strip's centre, 1 at the right's
    near = t < 0.5 if left else t > 0.5
    cols, t = cols[near], t[near]
    f = 1.0 - t if left else t         # the clipped strip's share of the line there
    rows = np.nonzero(flat)[0]
    px = sm[rows][:, cols]
    ok = px < SATURATED - 5.0          # (each channel clips on its own)
    o = other[rows][:, None, :]
    ratio = (px - o * (1.0 - f)[None, :, None]) / f[None, :, None] / np.maximum(o, 1.0)
    enough = ok.sum(axis=1).min(axis=1) >= max(8, cols.size // 8)
    if enough.sum() < max(3, 0.2 * rows.size):
        return None
    ratio = np.where(ok, ratio, np.nan)[enough]
    return np.clip(np.median(np.nanmedian(ratio, axis=1), axis=0), 1.0, 3.0).astype(np.float32)


def _strip_signal(img: np.ndarray, x0: int, x1: int) -> np.ndarray:
    """Mean colour of each row over columns ``x0:x1`` (rows x channels, float)."""
    s = np.ascontiguousarray(img[:, x0:x1])
    if s.ndim == 3 and s.shape[2] > 4:  # (cv2.reduce takes up to 4 channels)
        return np.concatenate([_strip_signal(s[:, :, c:c + 4], 0, s.shape[1])
                               for c in range(0, s.shape[2], 4)], axis=1)
    sig = cv2.reduce(s, 1, cv2.REDUCE_AVG, dtype=cv2.CV_32F)
    return sig.reshape(sig.shape[0], -1)


def _step_strength(sig: np.ndarray, half: int = 2) -> np.ndarray:
    """Each row's colour step in a (smoothed) row signal: half the colour distance between
    the rows ``half`` above and ``half`` below it (0 within ``half`` rows of either end)."""
    d = np.zeros(sig.shape[0])
    d[half:-half] = np.linalg.norm(sig[2 * half:] - sig[:-2 * half], axis=1) / 2.0
    return d


def _vertex(a: float, b: float, c: float) -> float:
    """Offset of the top of the parabola through three samples from the middle one."""
    den = a - 2 * b + c
    return 0.5 * (a - c) / den if den < 0 else 0.0


def _steps(sm: np.ndarray, min_step: float, half: int = 2) -> list[tuple[float, float]]:
    """Sub-pixel rows and sizes of the colour steps in a (smoothed) row signal, each step
    read between the rows ``half`` either side (:func:`_step_strength`)."""
    d = _step_strength(sm, half)
    peaks = []
    for i in np.flatnonzero((d[1:-1] >= d[:-2]) & (d[1:-1] > d[2:]) & (d[1:-1] > min_step)) + 1:
        peaks.append((float(i + _vertex(d[i - 1], d[i], d[i + 1])), float(d[i])))
    return peaks


def _step_at(d: np.ndarray, y: float, min_step: float, reach: int = 3) -> float | None:
    """Sub-pixel row of the strongest step within ``reach`` rows of ``y``, or None where
    none there reaches ``min_step`` (``d``: the signal's :func:`_step_strength`)."""
    n = d.shape[0]
    i0, i1 = max(2, int(y) - reach), min(n - 3, int(y) + reach + 1)
    if i1 - i0 < 3:
        return None
    w = d[i0:i1]
    k = int(np.argmax(w))
    if w[k] < min_step:
        return None
    if 0 < k < w.size - 1:
        return float(i0 + k + _vertex(w[k - 1], w[k], w[k + 1]))
    return float(i0 + k)


def _line_sides(steps: list[tuple[float, float]], sig: np.ndarray) -> list[bool]:
    """Which of ``steps`` (of the row signal ``sig``) are a side of a thin line across a
    band: a step and, at most :data:`LINE_WIDTH` rows below it, one back to the same colour,
    to within half the line's contrast (the tiles either side of a grout line differ by a
    few per cent; the grout between two rows of tiles, a seam, the ruled lines of a cutting
    mat). Band boundaries join two colours; a line has one on both sides, so it bounds no
    band, though it is as level as they are."""
    n = sig.shape[0]

    def at(y):
        return sig[int(np.clip(round(y), 0, n - 1))]

    side = [False] * len(steps)
    for i, (p, sp) in enumerate(steps):
        for j in range(i + 1, len(steps)):
            q, sq = steps[j]
            if q - p > LINE_WIDTH:
                break
            above, below = at(p - 2), at(q + 2)  # (the steps' own reach)
            contrast = np.linalg.norm(at(0.5 * (p + q)) - 0.5 * (above + below))
            if np.linalg.norm(below - above) < 0.5 * contrast and contrast > min(sp, sq):
                side[i] = side[j] = True
    return side


def _side_steps(img, x0, x1, min_step):
    """Steps of one margin strip: row, colour step vector, local tilt (deg), straightness,
    size, the colours above and below, and whether it is a side of a thin line
    (:func:`_line_sides`). Sharp steps, and soft ones that the sharp reading does not see
    (a band boundary out of focus, spread over several rows: the back edge of a table seen
    from near its front), read over :data:`SOFT_HALF` rows either side."""
    sig = cv2.GaussianBlur(_strip_signal(img, x0, x1), (1, 0), 1.2).reshape(img.shape[0], -1)
    n = sig.shape[0]
    sharp = [p for p in _steps(sig, min_step) if 4 <= p[0] <= n - 5]  # (not the frame)
    soft = [p for p in _steps(sig, min_step, SOFT_HALF)
            if 2 * SOFT_HALF <= p[0] <= n - 1 - 2 * SOFT_HALF
            and all(abs(p[0] - q[0]) > 2 * SOFT_HALF for q in sharp)]
    sharp = [(*p, line) for p, line in zip(sharp, _line_sides(sharp, sig), strict=True)]
    # The strip's thirds, each one's row signal (a straight edge steps in all three), and
    # how much each row varies across the strip (a wall, a table top, its face are uniform
    # along the rows at this scale; a checked cloth or wood grain is not).
    thirds = np.linspace(x0, x1, 4).astype(int)
    parts = [cv2.GaussianBlur(_strip_signal(img, a, max(a + 1, b)), (1, 0), 1.2).reshape(n, -1)
             for a, b in zip(thirds[:-1], thirds[1:], strict=True)]
    strip = cv2.GaussianBlur(np.ascontiguousarray(img[:, x0:x1]).astype(np.float32), (0, 0), 1.2)
    across = np.linalg.norm(strip.reshape(n, x1 - x0, -1).std(axis=1), axis=1)
    cx = 0.5 * (thirds[:-1] + thirds[1:])
    return (_read_steps(sig, parts, cx, across, sharp, 2)
            + _read_steps(sig, parts, cx, across, [(*p, False) for p in soft], SOFT_HALF))


def _read_steps(sig, parts, cx, across, steps, half: int):
    """Those of the steps ``(row, size, line)`` of a strip's row signal ``sig``, read over
    ``half`` rows either side, that cross the strip straight (the row signals ``parts`` of
    its thirds, centred at columns ``cx``) and bound two uniform bands (``across``: each
    row's variation across the strip), as :func:`_side_steps` returns them."""
    n = sig.shape[0]
    out = []
    if not steps:
        return out
    subs = [_step_strength(part, half) for part in parts]
    cxm = cx - cx.mean()
    # (the strongest steps, band boundaries before lines: the grout of a tiled wall steps
    # more than the wall's foot)
    for y, size, line in sorted(steps, key=lambda p: (p[2], -p[1]))[:16]:
        # (a band boundary steps as much in each third of the strip; a flank or a shadow's
        # edge crossing part of it steps in one third only, and the others' strongest
        # change near that row is noise, at any row: not a sign of a straight edge)
        ys = [_step_at(sub, y, 0.5 * size, reach=half + 1) for sub in subs]
        if any(v is None for v in ys):
            continue
        ys = np.asarray(ys)
        slope = float(np.dot(cxm, ys - ys.mean()) / np.dot(cxm, cxm))
        # (its departure from a straight line, in units of the sharp reading's: a soft step's
        # rows scatter with its spread)
        resid = float(np.abs(ys - ys.mean() - slope * cxm).max()) / (half / 2)
        above, below = slice(max(0, int(y) - 3 * half), max(1, int(y) - half + 1)), slice(
            min(n - 1, int(y) + half), min(n, int(y) + 3 * half + 1))
        a, b = sig[above].mean(axis=0), sig[below].mean(axis=0)
        if min(across[above].mean(), across[below].mean()) > 0.3 * np.linalg.norm(b - a):
            continue  # a line inside a pattern, not the boundary of two bands
        out.append((y, b - a, float(np.degrees(np.arctan(slope))), resid, size, a, b, line))
    return out


def _repeats(p, q) -> bool:
    """Whether two steps of one strip join the same two colours (a repeating pattern)."""
    size = min(np.linalg.norm(p[1]), np.linalg.norm(q[1]))
    return bool(np.linalg.norm(p[5] - q[5]) < 0.3 * size
                and np.linalg.norm(p[6] - q[6]) < 0.3 * size)


def level_edges(img: np.ndarray, max_roll_deg: float = 10.0, strip: tuple = STRIP
                ) -> list[LevelEdge]:
    """Band boundaries that cross both margin strips straight, at a plausible tilt.

    ``img`` is the working image (gray or BGR). A colour step in the left strip is
    paired with a step of the same colours in the right strip; each must be
    straight across its strip and tilted there as the line joining them (a grain,
    a heap's flank or a shadow's edge is not). A pair with a side of a thin line across a
    band (the grout between rows of tiles) in either strip is returned marked as a line
    (``line``): a level reference, but no band's boundary. ``strip``: the margin
    strips (fractions of the width). Returned top to bottom.
    """
    h, w = img.shape[:2]
    xs = [(int(a * w), max(int(a * w) + 3, int(b * w))) for a, b in strip]
    sig0 = _strip_signal(img, *xs[0])
    noise = float(np.median(np.linalg.norm(np.diff(sig0, axis=0), axis=1))) + 0.5
    min_step = max(6.0, 4.0 * noise)
    left, right = (_side_steps(img, a, b, min_step) for a, b in xs)
    xl, xr = (xs[0][0] + xs[0][1]) / 2, (xs[1][0] + xs[1][1]) / 2
    reach = (xr - xl) * np.tan(np.radians(max_roll_deg))
    cands = []
    for i, (yl, vl, tl, rl, *_) in enumerate(left):
        for j, (yr, vr, tr, rr, *_) in enumerate(right):
            if abs(yr - yl) > reach or max(rl, rr) > 1.5:
                continue
            roll = float(np.degrees(np.arctan2(yr - yl, xr - xl)))
            nl, nr = np.linalg.norm(vl), np.linalg.norm(vr)
            cos = float(np.dot(vl, vr) / (nl * nr + 1e-9))
            if cos < 0.9 or max(nl, nr) > 2.5 * min(nl, nr):
                continue
            # Each strip sees its step's own tilt; their mean is precise (within 1.3 deg of
            # the pair's tilt for true level edges): a pair tilted otherwise joins two
            # different steps (a face's top in one strip and its bottom in the other).
            if max(abs(tl - roll), abs(tr - roll)) > 3.0 or abs(0.5 * (tl + tr) - roll) > 1.5:
                continue
            cands.append((abs(np.log(nl / nr)) + (1 - cos), i, j, roll, float(min(nl, nr))))
    # A step that pairs about equally well with two steps of the other strip that repeat
    # each other (the same two colours: the rows of a checked cloth, seen at another phase
    # in each strip) belongs to a pattern: which pairing is right cannot be told.
    def ambiguous(c):
        return any(d[0] < c[0] + 0.15 and abs(d[3] - c[3]) > 0.3 and (
            (d[1] == c[1] and d[2] != c[2] and _repeats(right[d[2]], right[c[2]]))
            or (d[2] == c[2] and d[1] != c[1] and _repeats(left[d[1]], left[c[1]])))
            for d in cands)

    cands = [c for c in cands if not ambiguous(c)]
    if not cands:
        return []
    # Table edges are parallel (or nearly: converging, seen by a turned camera, they are
    # paired all the same): the tilt most of the candidate pairs' contrast agrees on is the
    # level direction; pairs off it come last, taken only where they cross no other.
    rolls = np.array([c[3] for c in cands])
    wts = np.array([c[4] for c in cands])
    ref = rolls[int(np.argmax([wts[np.abs(rolls - r) <= 0.3].sum() for r in rolls]))]
    out, used_l, used_r = [], set(), set()
    for _, i, j, roll, contrast in sorted(cands, key=lambda c: (abs(c[3] - ref) > 0.3, c[0])):
        if i in used_l or j in used_r:
            continue
        yl, yr = left[i][0], right[j][0]
        # Band boundaries do not cross one another.
        if any((yl - e.y_left) * (yr - e.y_right) <= 0 for e in out):
            continue
        used_l.add(i)
        used_r.add(j)
        out.append(LevelEdge(yl, yr, xl, xr, contrast, roll,
                             line=bool(left[i][7] or right[j][7])))
    return sorted(out, key=lambda e: e.y_left + e.y_right)


def level_roll(edges: list[LevelEdge], tol_deg: float = 0.3
               ) -> tuple[float | None, list[LevelEdge]]:
    """The roll most of the contrast of the edges agrees on, and the edges that agree.

    Table edges seen square are parallel: an edge tilted otherwise is not a level edge (a
    pairing of two different steps) and is dropped (:func:`level_lines` keeps edges that
    converge as a turned camera sees them). ``(None, [])`` when there are none.
    """
    if not edges:
        return None, []
    rolls = np.array([e.roll_deg for e in edges])
    wts = np.array([e.contrast for e in edges])
    support = np.array([wts[np.abs(rolls - r) <= tol_deg].sum() for r in rolls])
    k = int(np.argmax(support))
    agree = np.abs(rolls - rolls[k]) <= tol_deg
    ref = float(np.sum(rolls[agree] * wts[agree]) / np.sum(wts[agree]))
    return ref, [e for e, a in zip(edges, agree, strict=True) if a]


def level_lines(edges: list[LevelEdge], tol_deg: float = 0.3,
                max_spread_deg: tuple[float, float] = (3.0, 6.0), converge_deg: float = 0.15
                ) -> tuple[LevelLines | None, list[LevelEdge]]:
    """The level direction the edges agree on, and the edges that agree.

    Parallel where the edges are (:func:`level_roll`: one tilt, within ``tol_deg``). A table
    seen by a camera turned about the vertical shows edges converging to a vanishing point
    to one side: their tilts change in proportion to their rows. Such converging lines are
    taken where they explain more of the edges' contrast than the largest parallel set (each
    edge within ``tol_deg`` of them), or as much while the edges' tilts differ by over
    ``converge_deg`` (parallel edges of the generated scenes differ by 0.01 deg typically,
    0.09 at most: noise). Their tilts may differ by at most ``max_spread_deg``: the first
    for two edges (any two fit such lines), the second for three or more (whose fit is
    itself a check). A camera turned by 4 / 8 deg sees a bench scene's edges differ by
    about 0.2-1 / 1-3 deg. ``(None, [])`` when there are no edges.
    """
    roll, agree = level_roll(edges, tol_deg)
    if roll is None:
        return None, []
    x0 = edges[0].x_left
    parallel = LevelLines(x0, float(np.tan(np.radians(roll))))
    rows = np.array([e.y_left for e in edges])
    tilts = np.array([e.roll_deg for e in edges])
    slopes = np.tan(np.radians(tilts))
    wts = np.array([e.contrast for e in edges])
    best, best_support = None, -1.0
    for i in range(len(edges)):
        for j in range(i + 1, len(edges)):
            if abs(rows[j] - rows[i]) < 1.0:
                continue
            b = (slopes[j] - slopes[i]) / (rows[j] - rows[i])
            inl = np.abs(np.degrees(np.arctan(slopes[i] + b * (rows - rows[i]))) - tilts
                         ) <= tol_deg
            if wts[inl].sum() > best_support + 1e-9:
                best, best_support = inl, float(wts[inl].sum())
    parallel_support = float(sum(e.contrast for e in agree))
    if best is None or best.sum() < 2 or best_support < parallel_support - 1e-9:
        return parallel, agree
    spread = float(tilts[best].max() - tilts[best].min())
    if best_support <= parallel_support + 1e-9 and spread <= converge_deg:
        return parallel, agree
    # (the line of slope against row through the edges that agree, by their contrast)
    b, a = np.polyfit(rows[best], slopes[best], 1, w=np.sqrt(wts[best]))
    fits = np.abs(np.degrees(np.arctan(a + b * rows[best])) - tilts[best]) <= tol_deg
    if spread > max_spread_deg[int(best.sum() > 2)] or not fits.all():
        return parallel, agree
    return (LevelLines(x0, float(a), float(b), spread),
            [e for e, k in zip(edges, best, strict=True) if k])


@dataclass
class SceneClasses:
    """Segmentation of a scene (working-image masks).

    ``label``: 0 background (above the top level edge), 1 support surface (between
    it and the table's front), 2 below-support (under the second level edge),
    3 heap, 4 cast shadow. ``shadow_fraction`` is the shadow's share of the pixels
    that differed from the background model; ``evidence`` the difference from the
    model at 1 px blur (colour distance over the margins' noise, plus roughness, plus
    the chromaticity distance over its own scatter in the margins), used to place the
    contour.
    """

    label: np.ndarray
    heap: np.ndarray
    shadow: np.ndarray
    shadow_fraction: float
    evidence: np.ndarray | None = field(default=None, repr=False)
    grain_px: float = 1.0
    #: The image minus the background model, both at 1 px blur (H x W x channels), and
    #: the margins' median of its norm: what the contour's final placement projects.
    residual: np.ndarray | None = field(default=None, repr=False)
    residual_noise: float = 1.0
    #: The background model at 1 px blur (what ``residual`` was taken from).
    background: np.ndarray | None = field(default=None, repr=False)
    #: ``evidence`` without the roughness: how far the colour and hue alone differ.
    colour_evidence: np.ndarray | None = field(default=None, repr=False)
    #: The margin strips the bands were read in (fractions of the width).
    strip: tuple = STRIP


def _model(sig_l, sig_r, xl, xr, h, w, lines: LevelLines):
    """Background prediction: each strip's row signal carried along the level lines."""
    xs = np.arange(w, dtype=np.float32)[None, :]
    ys = np.arange(h, dtype=np.float32)[:, None]
    zero = np.zeros((h, w), np.float32)
    out = []
    if not lines.parallel:
        # (each pixel's line met at column x0, its slope there; b = 0 is the branch below,
        # in the float32 it was always computed in)
        dx = (xs - np.float32(lines.x0)).astype(np.float64)
        at_x0 = (ys - lines.a * dx) / (1.0 + lines.b * dx)
        slope_here = lines.a + lines.b * at_x0
    for sig, x0 in ((sig_l, xl), (sig_r, xr)):
        if lines.parallel:
            rows = np.ascontiguousarray(ys - (xs - np.float32(x0)) * np.float32(lines.a))
        else:
            rows = np.ascontiguousarray((at_x0 + (x0 - lines.x0) * slope_here)
                                        .astype(np.float32))
        parts = [cv2.remap(np.ascontiguousarray(sig[:, c:c + 4, None].transpose(0, 2, 1)
                                                .astype(np.float32)), zero, rows,
                           cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                 for c in range(0, sig.shape[1], 4)]
        out.append(np.concatenate([p.reshape(h, w, -1) for p in parts], axis=2))
    t = np.clip((xs - xl) / (xr - xl), 0.0, 1.0)[..., None].astype(np.float32)
    return out[0] + (out[1] - out[0]) * t


def _roughness(gray: np.ndarray, sigma: float) -> np.ndarray:
    """Local median of the gray-level change along the rows, over about ``2 sigma``.

    Only the change along the level direction counts: the edges of a flat, thin
    cast shadow and the streaks of wood grain run along the table, the texture of a
    heap of seeds does not. A median, not a mean: next to an edge (a heap's flank
    against the wall) fewer than half the pixels of the window see it, so the
    roughness does not spread beyond the heap.
    """
    dx = cv2.Sobel(cv2.GaussianBlur(gray, (0, 0), 0.7), cv2.CV_32F, 1, 0, ksize=3) / 8.0
    k = 2 * max(1, int(round(sigma))) + 1
    a = np.clip(np.abs(dx) * 8.0, 0, 255).astype(np.uint8)
    return cv2.medianBlur(a, k).astype(np.float32) / 8.0


def _gray_ratio(img: np.ndarray, model: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each pixel's ratio to the model (the mean over the channels, both offset by 1), and
    how far its channels' ratios depart from that mean at most (0 for one channel): near 0
    where only the light differs (a shadow, a lamp), not the colour.

    A channel the model has at white (:data:`SATURATED`: a warm white balance clips the
    red of a pale table) stands for a level the picture cannot show, at or above it: a
    shadow there is darker by the other channels' ratio or less, so that channel is left
    out of the mean and counts as departing only where it is darker than that ratio.
    """
    ratio = (img + 1.0) / (model + 1.0)
    k = ratio.mean(axis=2)
    if img.shape[2] == 1:
        return k, np.zeros(k.shape, np.float32)
    clipped = model >= SATURATED
    if not clipped.any():
        return k, np.abs(ratio / k[..., None] - 1.0).max(axis=2)
    seen = (~clipped).sum(axis=2)
    some = seen > 0  # (where every channel is clipped, all are taken as they are)
    k = np.where(some, np.where(clipped, 0.0, ratio).sum(axis=2) / np.maximum(seen, 1), k)
    dep = ratio / k[..., None] - 1.0
    dep = np.where(clipped & some[..., None], np.minimum(dep, 0.0), dep)
    return k.astype(np.float32), np.abs(dep).max(axis=2).astype(np.float32)


def _illumination_gain(sm: np.ndarray, model: np.ndarray, tex_ratio: np.ndarray, left, right,
                       bottom: int | None = None, min_gain: float = GAIN_MIN
                       ) -> np.ndarray | None:
    """Brightness of the picture over the band model's (H x W), where the light is not what
    a straight line between the margins carries; None where it departs from that line by
    ``min_gain`` or less everywhere between the strips above row ``bottom``, or by more than
    :data:`GAIN_MAX` somewhere (not the light: the heap itself, filling much of the blocks).

    The model carries each row's levels from the margin strips ``left`` and ``right``
    (column ranges) across the picture by a straight line. A lamp's pool of light, or a
    lens darkening the corners, makes the middle brighter or darker than that line, every
    middle pixel then differs from the model, and the whole middle is taken for the heap.
    Light changes all three channels by the same ratio and leaves the texture alone: the
    blocks of pixels (about a fortieth of the width, at least 16 px) whose ratio to the
    model is nearly gray, that are no rougher than the model (``tex_ratio``) and not
    overexposed (the wall and table around the heap; a cast shadow's too) give the
    ratio's mean. A smooth field is fitted to those means, weighted by their precision (a
    mottled cloth scatters far more than a wall) and robustly: blocks off it by over four
    times the scatter (a shadow, a heap of the table's colour and roughness) do not count.
    The field is 1 at the strips' centres, where the model is right: ``1 + u(q) P(q, t)``,
    ``q`` the column from -1 at the left strip's centre to 1 at the right's, ``u = 1 -
    q^2``, ``t`` the row over the height, ``P`` quadratic in each: a radial fall-off, a pool
    of light centred anywhere.
    Rows from ``bottom`` on (the cloth or floor below the table's front) are not fitted.
    """
    h, w = sm.shape[:2]
    # (the field is smooth, and ``sm`` smoothed over a grain: read at a quarter of a
    # block's side, in blocks of 4 x 4 such pixels)
    f = max(4, w // 160)
    nb = 4 * f
    hb, wb = h // nb, w // nb
    if hb < 3 or wb < 6:
        return None

    def shrink(a):
        return cv2.resize(np.ascontiguousarray(a[: hb * nb, : wb * nb], np.float32),
                          (4 * wb, 4 * hb), interpolation=cv2.INTER_AREA).reshape(
                              4 * hb, 4 * wb, -1)

    sm_, model_ = shrink(sm), shrink(model)
    k, chroma = _gray_ratio(sm_, model_)
    use = (chroma < 0.04) & (shrink(tex_ratio)[..., 0] < 1.4) & (model_.mean(axis=2) > 20.0) \
        & (sm_.min(axis=2) < SATURATED)
    cols = (np.arange(4 * wb) + 0.5) * f
    use &= ((cols >= left[1]) & (cols < right[0]))[None, :]
    if bottom is not None:
        use &= ((np.arange(4 * hb) + 0.5) * f < bottom)[:, None]

    def blocks(a):
        return a.reshape(hb, 4, wb, 4).sum(axis=(1, 3), dtype=np.float64)

    cnt = blocks(use.astype(np.float32))
    mean = blocks(np.where(use, k, 0.0)) / np.maximum(cnt, 1.0)
    var = blocks(np.where(use, k * k, 0.0)) / np.maximum(cnt, 1.0) - mean ** 2
    ok = cnt >= 8
    if ok.sum() < 30:
        return None
    xl, xr = 0.5 * (left[0] + left[1]), 0.5 * (right[0] + right[1])
    q = (np.arange(w) - 0.5 * (xl + xr)) / (0.5 * (xr - xl))
    u = np.clip(1.0 - q * q, 0.0, None)
    fx = np.stack([u, u * q, u * q * q], axis=1)              # W x 3
    t = np.arange(h) / h - 0.5
    gy = np.stack([np.ones(h), t, t * t], axis=1)             # H x 3
    centre = nb // 2 + nb * np.arange(max(hb, wb))
    a = np.einsum("ia,jb->ijab", gy[centre[:hb]], fx[centre[:wb]])[ok].reshape(-1, 9)
    b = mean[ok] - 1.0
    sd = np.sqrt(np.maximum(var[ok], 0.0) / cnt[ok])
    prec = 1.0 / (sd + np.median(sd) + 1e-4)
    wgt = np.ones(b.size)
    for _ in range(6):
        ww = wgt * prec
        c, *_ = np.linalg.lstsq(a * ww[:, None], b * ww, rcond=None)
        z = (b - a @ c) * prec
        z = z / (4.0 * 1.4826 * np.median(np.abs(z[wgt > 0])) + 1e-9)
        wgt = np.where(np.abs(z) < 1.0, (1 - z * z) ** 2, 0.0)
    gain = (1.0 + gy @ c.reshape(3, 3) @ fx.T).astype(np.float32)
    inner = gain[:bottom, left[1]:right[0]]
    departs = float(np.abs(inner - 1.0).max())
    return gain if min_gain < departs <= GAIN_MAX else None


def _pattern_floor(evidence: np.ndarray, left, right, xl: float, xr: float,
                   lines: LevelLines, g: float, share: float = PATTERN_SHARE,
                   wall_ends: tuple[float, float] | None = None) -> np.ndarray:
    """Least evidence (H x W) for a pixel to differ from the bands: 1, or more in rows
    whose background departs from the model by itself (the grout and the tiles of a tiled
    wall, the lines of a printed mat: the model carries a row's mean colour, and such a
    pattern is not one colour along the row).

    The margin strips show what the background does: in each row of each strip, the
    evidence that a ``share`` of its pixels reach, at its most over a grain of rows, and
    carried along the level lines like the model, raised by :data:`PATTERN_RAISE`. A
    pattern fills the strip; so the strip's outer half must show it too (the heap's toe,
    or its shadow, reaching into the strip from the picture's middle is no pattern, and
    must still be seen there). Above the wall's foot (``wall_ends``: its row at the left
    and right strip's centre), where a heap standing on the table below does not reach the
    margins, the whole strip is enough: a tiled wall's upright grout lines, a tile or more
    apart, may miss a strip's outer half.
    """
    h, w = evidence.shape
    k = 2 * max(1, int(round(g))) + 1

    def reached(cols):  # (each row's value at that rank: a partition, ten times a quantile's speed)
        part = evidence[:, cols]
        rank = int((1.0 - share) * (part.shape[1] - 1))
        return np.partition(part, rank, axis=1)[:, rank]

    ends = []
    feet = wall_ends or (None, None)
    for (a, b), outer, foot in ((left, slice(left[0], sum(left) // 2), feet[0]),
                                (right, slice(sum(right) // 2, right[1]), feet[1])):
        whole = reached(slice(a, b))
        q = np.minimum(whole, reached(outer))
        if foot is not None:
            wall = slice(0, int(np.clip(foot, 0, h)))
            q[wall] = whole[wall]
        ends.append(cv2.dilate(q.astype(np.float32)[:, None], np.ones((k, 1), np.uint8)))
    if PATTERN_RAISE * max(float(e.max()) for e in ends) <= 1.0:
        return np.ones((h, w), np.float32)  # (a plain background: nothing to carry)
    return np.maximum(1.0, PATTERN_RAISE * _model(ends[0], ends[1], xl, xr, h, w, lines)[..., 0])


def _blown(img: np.ndarray, model: np.ndarray, level: float = SATURATED) -> np.ndarray:
    """Pixels saturated in every channel and brighter than the model: overexposed
    background, whatever the model says it should be."""
    least = img[..., 0]
    for ch in range(1, img.shape[2]):
        least = np.minimum(least, img[..., ch])
    blown = least >= level
    if blown.any():  # (rare: only these pixels are compared with the model)
        blown[blown] = img[blown].mean(axis=1) > model[blown].mean(axis=1)
    return blown


def segment_scene(img: np.ndarray, edges: list[LevelEdge], level: float | LevelLines,
                  grain_px: float | None = None, strip: tuple = STRIP) -> SceneClasses:
    """Heap and shadow masks of a bench scene (see the module notes).

    A pixel belongs to the heap when its colour or its texture (the local change of
    gray levels along the rows, over about a grain) differs from the background
    model; to the cast shadow when it differs only by being darker, by the same
    ratio in all three channels, is not rough like seeds, and lies on the support
    surface. Brighter so, by less than :data:`GAIN_MAX` and no rougher than that light
    makes it, it is more light on the support (a patch the light's field leaves), not
    the heap.

    Parameters
    ----------
    img : ndarray, BGR (or gray) working image.
    edges : level edges of the scene (:func:`level_edges`), top to bottom.
    level : the level direction: a roll (deg), or the level lines of :func:`level_lines`
        (converging where the camera is turned about the vertical).
    grain_px : smoothing scale (default 0.4 % of the diagonal, about a seed).
    strip : the margin strips the bands are read in (:data:`STRIP`, or
        :data:`NARROW_STRIP` where the heap reaches into those).
    """
    h, w = img.shape[:2]
    g = grain_px or max(1.0, 4e-3 * float(np.hypot(h, w)))
    f32 = img.astype(np.float32).reshape(h, w, -1)
    sm = cv2.GaussianBlur(f32, (0, 0), g).reshape(h, w, -1)
    gray = f32.mean(axis=2)
    tex = _roughness(gray, g)
    (a0, a1), (b0, b1) = ((int(a * w), max(int(a * w) + 1, int(b * w))) for a, b in strip)
    xl, xr = (a0 + a1) / 2, (b0 + b1) / 2
    lines = level if isinstance(level, LevelLines) else LevelLines(
        xl, float(np.tan(np.radians(level))))
    # (the lightly smoothed image too, for placing the contour: a model as sharp as
    # the image it is compared with, so band edges cancel)
    sharp = cv2.GaussianBlur(f32, (0, 0), 1.0).reshape(h, w, -1)
    nc = sm.shape[2]
    both = np.concatenate([sm, tex[..., None], sharp], axis=2)
    sig_l, sig_r = _strip_signal(both, a0, a1), _strip_signal(both, b0, b1)
    # An overexposed strip is flat white: its rows' roughness is the other strip's, and
    # its colour is what the picture between the strips says it would have been.
    flat_l, flat_r = (s[:, :nc].min(axis=1) >= SATURATED for s in (sig_l, sig_r))
    for sig, other, flat, other_flat, is_left in ((sig_l, sig_r, flat_l, flat_r, True),
                                                  (sig_r, sig_l, flat_r, flat_l, False)):
        sig[flat, nc] = np.maximum(sig[flat, nc], other[flat, nc])
        rows = flat & ~other_flat  # (where both are white, neither says what the light is)
        if rows.any():
            ratio = _unclipped_ratio(sm, rows, other[:, :nc], (a1, b0), (xl, xr), is_left)
            if ratio is not None:
                for part in (slice(0, nc), slice(nc + 1, 2 * nc + 1)):
                    sig[rows, part] = np.maximum(sig[rows, part], ratio * other[rows, part])
    model = _model(sig_l, sig_r, xl, xr, h, w, lines)
    model, tex_model, sharp_model = model[..., :nc], model[..., nc], model[..., nc + 1:]
    tex_ratio = (tex + 0.3) / (tex_model + 0.3)
    bottom = int(max(edges[-1].y_left, edges[-1].y_right)) if len(edges) >= 2 else None
    gain = _illumination_gain(sm, model, tex_ratio, (a0, a1), (b0, b1), bottom)
    if gain is not None:
        model = model * gain[..., None]
        sharp_model = sharp_model * gain[..., None]
    # Noise of the prediction, from the strips themselves.
    resid = np.concatenate([(sm[:, a0:a1] - model[:, a0:a1]).reshape(-1, sm.shape[2]),
                            (sm[:, b0:b1] - model[:, b0:b1]).reshape(-1, sm.shape[2])])
    sigma = float(np.median(np.linalg.norm(resid, axis=1))) + 0.5
    diff = np.linalg.norm(sm - model, axis=2)
    # Where the light saturates the picture (a wall by the window) the model, carried
    # from a margin lit less, is darker than the picture can tell: no evidence there.
    diff[_blown(sm, model)] = 0.0
    # Seeds are rougher than a table or a wall (only changes along the rows count, so
    # the edges of bands and of a flat shadow do not). Colour and roughness add up:
    # seeds close to the table in colour still differ in texture.
    rough = np.log2(np.maximum(tex_ratio, 1.0))
    evidence = cv2.GaussianBlur(diff / max(10.0, 5.0 * sigma) + rough, (0, 0), 0.5 * g)
    # (the wall's foot, where the table is seen as a band below it: the top band boundary)
    wall_ends = (float(edges[0].y_at(xl)), float(edges[0].y_at(xr))) if len(edges) >= 2 \
        else None
    differs = evidence > _pattern_floor(evidence, (a0, a1), (b0, b1), xl, xr, lines, g,
                                        wall_ends=wall_ends)
    rough = rough > 1.0
    # Only between the strips, and above the lowest level edge (the cloth or floor).
    xs = np.arange(w)
    differs[:, : a1] = False
    differs[:, b0:] = False
    label = np.zeros((h, w), np.uint8)
    ys = np.arange(h)[:, None].astype(np.float32)
    if edges:
        # The heap's footprint ends before the table's front edge. Below: the front face,
        # a cloth, a floor.
        front = edges[_front_edge(differs, edges, g, a1, b0)]
        below = ys > front.y_at(xs)[None, :] - 1.0
        differs &= ~below
        label[below] = 2
        label[(ys > edges[0].y_at(xs)[None, :]) & ~below] = 1
    # A cast shadow: darker than the prediction by the same ratio in every channel, and
    # not rough like seeds, nor for its light (:data:`SHADOW_MAX_TEXTURE`).
    shadow = np.zeros((h, w), bool)
    if sm.shape[2] == 3:
        k, chroma = _gray_ratio(sm, model)
        # (differing from the table by its light alone: by one ratio in every channel)
        light = differs & (chroma < 0.035) & ~rough & (label == 1)
        shadow = light & (k < 0.97) & (tex_ratio <= SHADOW_MAX_TEXTURE * k)
        # More light on the table than the margins' line carries (a lamp's pool, a patch
        # the light field's smooth fit leaves): its texture raised by that ratio and no
        # more (seeds add their own).
        differs &= ~(light & (k > 1.0) & (k < 1.0 + GAIN_MAX)
                     & (tex_ratio <= LIT_MAX_TEXTURE * k))
    heap = differs & ~shadow
    # Thin horizontal slivers along a band boundary beside the heap (its colour blurred
    # into a strong edge) are not heap: open with a vertical line about three grains tall
    # (a cast shadow's soft rim, mixed with the heap's colour where it meets the toe, too)
    k = 2 * max(1, int(round(1.5 * g))) + 1
    heap = cv2.morphologyEx(heap.astype(np.uint8), cv2.MORPH_OPEN, np.ones((k, 1), np.uint8)) > 0
    # Specks (a blotch on the wall, a grain's glint) are not the heap.
    n, comp, stats, _ = cv2.connectedComponentsWithStats(heap.astype(np.uint8), connectivity=8)
    big = stats[:, cv2.CC_STAT_AREA] >= 2e-3 * h * w
    big[0] = False
    heap = big[comp]
    n_diff = max(int(differs.sum()), 1)
    label[heap] = 3
    label[shadow] = 4
    # The same evidence unsmoothed (the image at 1 px blur against a model as sharp), for
    # placing the contour: colour distance in units of the margins' noise, plus roughness
    # (and chromaticity, below).
    def margins_median(a):
        return float(np.median(np.concatenate([a[:, a0:a1].ravel(), a[:, b0:b1].ravel()])))

    residual = sharp - sharp_model
    residual[_blown(sharp, sharp_model)] = 0.0
    d_sharp = np.linalg.norm(residual, axis=2)
    noise = margins_median(d_sharp) + 0.5
    colour = d_sharp / noise
    if nc == 3:
        # Seeds close to the table in colour and gray can still differ in hue (lentils on
        # oak): the distance in chromaticity adds, in units of the margins' own scatter of
        # it plus a floor (a gray table's chromaticity is noise alone).
        dc = _chromaticity_distance(sharp, sharp_model)
        colour = colour + dc / (CHROMA_FLOOR + margins_median(dc))
    evidence = colour + np.log2(np.maximum(tex_ratio, 1.0))
    return SceneClasses(label, heap, shadow, float(shadow.sum()) / n_diff,
                        evidence=evidence, grain_px=g, residual=residual,
                        residual_noise=noise, background=sharp_model,
                        colour_evidence=colour, strip=strip)


def _chromaticity_distance(img: np.ndarray, model: np.ndarray) -> np.ndarray:
    """Distance between the chromaticities (each channel over their sum) of two images.

    Independent of brightness, so a heap of the table's hue but another gray level adds
    nothing here (the colour distance holds that), and one of another hue at the same
    gray level does. The 3 gray levels added to each sum keep dark pixels' noise small.
    """
    # (channel by channel: four times faster than along the last axis of an H x W x 3 array)
    ci = [img[..., c] for c in range(3)]
    cm = [model[..., c] for c in range(3)]
    si = 1.0 / (ci[0] + ci[1] + ci[2] + 3.0)
    sm = 1.0 / (cm[0] + cm[1] + cm[2] + 3.0)
    return np.sqrt(sum((a * si - b * sm) ** 2 for a, b in zip(ci, cm, strict=True)))


def _front_edge(differs: np.ndarray, edges: list[LevelEdge], g: float, x0: int, x1: int
                ) -> int:
    """Index of the level edge that is the table's front (the support's lower end).

    The second band boundary from the top (the first when the table top is seen edge-on
    or its back edge is hidden), unless the heap continues across it: a straight line of
    the table's own pattern (a streak of wood grain, a seam) runs under the heap, and
    over a stretch of columns the pixels both a few grains above and below it differ
    from the bands. (Where they differ all along the edge, it is a patterned cloth below,
    not the heap.)
    """
    h = differs.shape[0]
    cols = np.arange(x0, x1)
    lo, hi = max(1, int(round(1.5 * g))), max(2, int(round(3.0 * g)))
    for k in range(min(1, len(edges) - 1), len(edges) - 1):
        yl = np.round(edges[k].y_at(cols)).astype(int)
        band = np.arange(lo, hi + 1)
        up = differs[np.clip(yl[None, :] - band[:, None], 0, h - 1), cols].mean(axis=0) > 0.5
        dn = differs[np.clip(yl[None, :] + band[:, None], 0, h - 1), cols].mean(axis=0) > 0.5
        if (up & dn).sum() < 4 * g or dn.mean() > 0.5:
            return k
    return len(edges) - 1


def refine_profile(x: np.ndarray, y: np.ndarray, evidence: np.ndarray, grain_px: float,
                   *, residual: np.ndarray | None = None,
                   background: np.ndarray | None = None, residual_noise: float = 1.0,
                   band_rows: np.ndarray | None = None,
                   return_step: bool = False):
    """Rows of the upper contour where the scene stops matching the background model.

    The region was found on a smoothed image at a fixed threshold: its boundary lies
    where the smoothed evidence reaches that level, up to a few grains outside the edge
    where the heap stands out strongly (or where JPEG ringing beside a strong edge
    looks rough) and inside it where it stands out little, which bends and tilts a
    flank. ``evidence`` is the unsmoothed difference from the background model (colour
    distance in units of the margins' noise, plus roughness and chromaticity distance),
    about 1-2 on the wall or table and larger on the heap.

    Each column's evidence is read along a smoothed version of the coarse boundary and
    averaged with its neighbours over a few grains along it (the edge is straight at
    that scale; a single column is too noisy). In that profile the boundary is the step
    *up from the background level*, the one of largest ratio between the evidence below
    and above it (a larger step further inside, where the heap stands out more from the
    table than from the wall, is not the edge), placed where the profile crosses half
    way between the levels just above and just below it (a blurred step's centre),
    those levels read again clear of the blurred step. With ``residual`` (the image
    minus the background model ``background``, both H x W x channels, the residual's
    norm's noise ``residual_noise``) each column's row is then placed where the colour
    is half way between those levels (see :func:`_colour_crossing`): the evidence does
    not rise linearly across an edge, and its half-way point moves with the contrast.
    ``band_rows`` (band boundaries x columns: the rows of the level edges at ``x``) says
    where a boundary of the background passes near the edge.

    Returns the refined rows, and with ``return_step`` also each column's step (the
    level below the edge minus the level above it, in ``evidence`` units): where it is
    a few units only, the heap barely stands out there and the row is a guess.
    """
    from scipy.ndimage import median_filter, uniform_filter1d

    y = np.asarray(y, float)
    n_s = max(7, int(round(6 * grain_px)) | 1)
    ref = median_filter(y, size=n_s, mode="nearest")          # bumps of a few grains out
    ref = uniform_filter1d(ref, max(3, n_s // 2), mode="nearest")
    reach = int(round(6 * grain_px))   # how far the coarse boundary may be off
    m, c = _reading_scales(grain_px)
    ks = np.arange(-reach - m, reach + m + 1)
    mx, my = _grid(x, ref, ks)
    prof, cs = _profiles_along(_sample_along(evidence, mx, my), c)
    i = np.arange(m, ks.size - m + 1)
    below = (cs[:, i + m] - cs[:, i]) / m
    above = (cs[:, i] - cs[:, i - m]) / m
    # (the background level is about 1: the ratio is taken with that floor)
    kb = np.argmax(np.log1p(below) - np.log1p(above), axis=1)
    rows = np.arange(prof.shape[0])
    pos = _half_crossing(prof, i[kb], 0.5 * (below[rows, kb] + above[rows, kb]), m)
    # The largest ratio lies outside the step's centre (the ratio is most sensitive to
    # the level above it), so the level below was read partly over the blurred step
    # and the half-way level came out low: outside the edge by up to a pixel where the
    # heap stands out strongly (against a light wall) and not where it stands out little
    # (against the table), which tilts a flank crossing both. Read both levels again
    # clear of the step, on either side of the crossing found, and cross again.
    gap = _GAP
    for _ in range(2):
        k0 = np.clip(np.round(pos).astype(int), gap + m, ks.size - gap - m)
        above, below = _levels_clear_of(cs, k0, gap, m)
        pos = _half_crossing(prof, k0, 0.5 * (above + below), gap + 1, fallback=pos)
    if residual is not None:
        if background is None:
            raise ValueError("refine_profile: a residual needs the background model it was "
                             "taken from (background=)")
        near = np.zeros(len(x), bool)
        if band_rows is not None and len(band_rows):
            # (a band boundary within reach of the levels read on either side of the edge)
            k_band = np.asarray(band_rows, float).reshape(-1, len(x)) - my[None, :, 0]
            near = (np.abs(k_band - pos[None, :]) <= gap + m + 1).any(axis=0)
        pos = _colour_crossing(residual, background, residual_noise, mx, my, pos, m, gap, c,
                               near)
    y_edge = (ref + ks[0] + pos).astype(float)
    if return_step:
        return y_edge, (below - above).astype(float)
    return y_edge


def edge_step(x: np.ndarray, y: np.ndarray, evidence: np.ndarray, grain_px: float
              ) -> np.ndarray:
    """Each column's step of ``evidence`` across the edge at rows ``y`` (from
    :func:`refine_profile`): its level over two grains inside the edge minus that over two
    grains outside, both read 2 px clear of it and averaged over neighbouring columns as
    :func:`refine_profile` reads them."""
    m, c = _reading_scales(grain_px)
    ks = np.arange(-_GAP - m, _GAP + m + 1)
    mx, my = _grid(x, y, ks)
    _, cs = _profiles_along(_sample_along(evidence, mx, my), c)
    above, below = _levels_clear_of(cs, np.full(len(x), _GAP + m), _GAP, m)
    return (below - above).astype(float)


def _reading_scales(grain_px: float) -> tuple[int, int]:
    """How far on either side of an edge its levels are read (two grains) and how many
    columns on either side each profile is averaged with (a grain and a half)."""
    return max(2, int(round(2 * grain_px))), max(1, int(round(1.5 * grain_px)))


def _grid(x: np.ndarray, rows: np.ndarray, ks: np.ndarray):
    """Sampling grid across an edge: column ``x``, rows ``rows + ks`` (one row per column)."""
    mx = np.repeat(np.asarray(x, np.float32)[:, None], ks.size, axis=1)
    my = (np.asarray(rows, float)[:, None] + ks[None, :]).astype(np.float32)
    return mx, my


def _colour_crossing(residual, background, noise, mx, my, pos, m, gap, c, near):
    """Each column's edge where the colour is half way from the background's to the heap's.

    The evidence is not linear in the heap's share of a pixel: the norm of a noisy
    residual stays near the noise until the heap's share outgrows it, the chromaticity
    of a mixture moves unevenly, and the roughness of a window reaches past an edge.
    So its half-way crossing (``pos``) moves with the contrast by a few tenths of a
    pixel, inward or outward, and a flank whose contrast changes along it (its lit
    side, the wall above the table) tilts. The colour itself mixes linearly across a
    blurred edge: the residual from the background model (sampled on the grid ``mx``,
    ``my`` and averaged over ``2 c + 1`` columns like the evidence), projected on the
    step between its levels read clear of the edge on either side, goes from 0 to 1
    whatever the contrast, and its noise averages out.

    Where a band boundary of the background (the table's back edge) passes near the
    edge, the heap differs from the wall above it and from the table below it by two
    different colours, and the residual is not one step: with the edge just above the
    boundary it first steps by the heap's difference from the wall, then by its
    difference from the table, and the half-way crossing on either lies a pixel or two
    off. In the columns ``near`` such a boundary only the part of the colour that it
    does not change is projected on: the step made orthogonal to the background model's
    own change across the profile (``background``, sampled like the residual), the same
    step whichever band the heap stands in front of. (Only there: elsewhere that change
    is the wood grain's stripes, which the model carries from the margins only roughly,
    and its colour is the table's own, which a heap of the table's hue also differs by.)

    Where that step is under 3 times the pixels' ``noise`` (a heap told from the table
    by its texture alone), or the crossing lies over a pixel from ``pos`` (what no
    projection mends), the column keeps ``pos``.
    """
    def channels(a):
        a = np.asarray(a)
        return a.reshape(a.shape[0], a.shape[1], -1)

    d, cs = _profiles_along(_sample_along(channels(residual), mx, my), c)
    _, cs_b = _profiles_along(_sample_along(channels(background), mx, my), c)
    out = pos
    for _ in range(2):
        k0 = np.clip(np.round(out).astype(int), gap + m, d.shape[1] - gap - m)
        above, below = _levels_clear_of(cs, k0, gap, m)
        b_out, b_in = _levels_clear_of(cs_b, k0, gap, m)
        step = below - above
        band = b_in - b_out            # the background's own change across the edge
        nb = np.linalg.norm(band, axis=1)
        unit = band / np.maximum(nb, 1e-6)[:, None]
        along = np.where(near & (nb > 3.0 * noise), np.einsum("rc,rc->r", step, unit), 0.0)
        step = step - along[:, None] * unit
        size = np.linalg.norm(step, axis=1)
        share = np.einsum("rkc,rc->rk", d - above[:, None, :], step) / np.maximum(
            size, 1e-6)[:, None] ** 2
        half = _half_crossing(share, k0, np.full(k0.size, 0.5), gap + 1, fallback=out)
        out = np.where((size > 3.0 * noise) & (np.abs(half - pos) <= 1.0), half, pos)
    return out


def _sample_along(image: np.ndarray, mx: np.ndarray, my: np.ndarray) -> np.ndarray:
    """``image`` (H x W, or H x W x channels) sampled on the grid ``mx``, ``my`` (a row of
    samples across the edge per column), bilinearly."""
    img = np.ascontiguousarray(image, np.float32)
    chans = [img] if img.ndim == 2 else [np.ascontiguousarray(img[..., k])
                                          for k in range(img.shape[2])]
    prof = np.stack([cv2.remap(ch, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                     for ch in chans], axis=-1)
    return prof[..., 0] if img.ndim == 2 else prof


def _profiles_along(prof: np.ndarray, c: int):
    """Profiles across the edge (:func:`_sample_along`), each averaged with its ``c``
    neighbouring columns on either side, and their cumulative sums across the edge (a
    leading zero column)."""
    from scipy.ndimage import uniform_filter1d

    prof = uniform_filter1d(prof, 2 * c + 1, axis=0, mode="nearest")
    cs = np.concatenate([np.zeros((prof.shape[0], 1) + prof.shape[2:]),
                         np.cumsum(prof, axis=1)], axis=1)
    return prof, cs


def _levels_clear_of(cs: np.ndarray, k0: np.ndarray, gap: int, m: int):
    """Mean levels over ``m`` samples above and below index ``k0``, ``gap`` clear of it,
    of each row of a profile given by its cumulative sums ``cs`` (leading zero column)."""
    rows = np.arange(k0.size)
    above = (cs[rows, k0 - gap] - cs[rows, k0 - gap - m]) / m
    below = (cs[rows, k0 + gap + m] - cs[rows, k0 + gap]) / m
    return above, below


def _half_crossing(prof: np.ndarray, b: np.ndarray, half: np.ndarray, reach: int,
                   fallback: np.ndarray | None = None) -> np.ndarray:
    """Sub-pixel index where each row of ``prof`` rises through ``half``, nearest ``b``.

    Rows with no upward crossing within ``reach`` of ``b`` keep ``fallback`` (``b - 0.5``
    when none is given).
    """
    rows = np.arange(prof.shape[0])
    offs = np.arange(-reach, reach + 1)
    idx = np.clip(b[:, None] + offs[None, :], 1, prof.shape[1] - 1)
    lo, hi = prof[rows[:, None], idx - 1], prof[rows[:, None], idx]
    up = (lo < half[:, None]) & (hi >= half[:, None])
    j = np.argmin(np.where(up, np.abs(offs)[None, :], 10 * reach), axis=1)
    ii = idx[rows, j]
    lo, hi = prof[rows, ii - 1], prof[rows, ii]
    frac = np.clip((half - lo) / np.maximum(hi - lo, 1e-6), 0.0, 1.0)
    base = b - 0.5 if fallback is None else fallback
    return np.where(up.any(axis=1), ii - 1 + frac, base)
