"""Marks drawn over a photo: red dots and red-lettered labels on the slope.

Photos handed on from a lab often carry the measurer's own construction burned in (e.g. the
``sudut_*`` photos of ``../shared/photos``: black angle lines between red dots, white boxes with
red labels "Theta0: 17.72 deg" on the flank). The heap's outline then runs along the drawn lines
and around the label boxes, and no fit of it is the slope's angle. This module finds such marks
by colour (saturated red is neither a grain, a shadow nor a table) and says whether they lie on
the measured slope; the pipeline refuses the photo with that reason rather than report the
drawing. Red marks away from the slope (a scale arrow along the floor or a wall) are left alone.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

#: a pixel is "drawn red" when its red channel is this bright and this far above the others
RED_MIN, RED_OVER = 120, 70
#: a label box: near-white (all channels >= WHITE_MIN), mostly filling its bounding box
WHITE_MIN, BOX_FILL = 240, 0.75
#: drawn marks cover less than this fraction of the image (the sudut photos: 0.1-0.3 %)
MAX_RED_FRACTION = 0.01


@dataclass
class Marks:
    """Red marks and label boxes found in an image (coordinates in its pixels)."""

    dots: list  # (x, y) centres of small compact red blobs
    labels: list  # (x, y, w, h) of near-white boxes holding red lettering
    red_mask: np.ndarray

    @property
    def count(self) -> int:
        return len(self.dots) + len(self.labels)


def _redness(bgr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The red channel and how far it stands above the other two (uint8, saturating at 0)."""
    bgr = np.ascontiguousarray(bgr, dtype=np.uint8)
    b, g, r = cv2.split(bgr)
    return r, cv2.subtract(r, cv2.max(g, b))


def red_mask(bgr: np.ndarray) -> np.ndarray:
    """Pixels drawn in saturated red (uint8 arithmetic: a 12 MP photo in a few ms)."""
    r, over = _redness(bgr)
    return (r >= RED_MIN) & (over >= RED_OVER)


def _stands_out_red(over: np.ndarray, labels: np.ndarray, i: int, box) -> bool:
    """Whether red blob ``i`` of ``labels`` (bounding ``box``) is redder than what surrounds
    it, a ring as wide again as the blob, by ``RED_OVER``: a dot drawn on the slope is (200
    against 0 on the bead photos), a bright grain of a reddish heap is not (70-80 against
    35-60: lentils, after a gamma curve)."""
    x, y, w, h = box
    pad = max(w, h)
    y0, y1 = max(0, y - 2 * pad), min(over.shape[0], y + h + 2 * pad)
    x0, x1 = max(0, x - 2 * pad), min(over.shape[1], x + w + 2 * pad)
    blob = (labels[y0:y1, x0:x1] == i).astype(np.uint8)   # (the blob's patch only)
    near = cv2.dilate(blob, np.ones((2 * pad + 1, 2 * pad + 1), np.uint8)) > 0
    ring = near & ~cv2.dilate(blob, np.ones((3, 3), np.uint8)).astype(bool)
    patch = over[y0:y1, x0:x1]
    if not ring.any():
        return True
    return float(np.median(patch[blob > 0])) - float(np.median(patch[ring])) >= RED_OVER


def _min_area(shape) -> int:
    return max(4, int(2e-5 * shape[0] * shape[1]))


def find_marks(bgr: np.ndarray, red: np.ndarray | None = None) -> Marks:
    """Red dots and red-lettered white labels in a BGR image (``red``: its :func:`red_mask`,
    if already made)."""
    red = red_mask(bgr) if red is None else red
    red_u8 = red.astype(np.uint8)
    n, lab, stats, cent = cv2.connectedComponentsWithStats(red_u8, connectivity=8)
    min_area = _min_area(red.shape)
    img = np.ascontiguousarray(bgr, dtype=np.uint8)
    white = cv2.inRange(img, (WHITE_MIN,) * 3, (255,) * 3) // 255
    # the lettering cuts holes in a label: close them so that the box is one component
    k = max(3, int(0.004 * max(red.shape)))
    white = cv2.morphologyEx(white | red_u8, cv2.MORPH_CLOSE, np.ones((k, k), np.uint8))
    nw, wlab, wstats, _ = cv2.connectedComponentsWithStats(white, connectivity=8)
    labels, in_label = [], np.zeros(red.shape, bool)
    for i in range(1, nw):
        x, y, w, h, area = wstats[i]
        if area < 20 * min_area or w < 2 * h or area < BOX_FILL * w * h:
            continue  # labels are wide rectangles; glints on grains are small and round
        box = red[y:y + h, x:x + w]
        if box.sum() >= min_area:
            labels.append((int(x), int(y), int(w), int(h)))
            in_label[y:y + h, x:x + w] = True
    dots, over = [], None
    for i in range(1, n):
        x, y, w, h, area = stats[i]
        if area < min_area or in_label[int(cent[i][1]), int(cent[i][0])]:
            continue
        small = max(w, h) <= 0.02 * max(red.shape)
        if not (small and max(w, h) <= 3 * min(w, h) and area >= 0.5 * w * h):
            continue  # a dot is compact
        if over is None:
            _, over = _redness(img)
        if _stands_out_red(over, lab, i, (x, y, w, h)):  # and drawn
            dots.append((float(cent[i][0]), float(cent[i][1])))
    return Marks(dots, labels, red)


def marks_on_slope(marks: Marks, slope_xy: np.ndarray, reach: float) -> list[str]:
    """What of ``marks`` lies within ``reach`` pixels of the slope points ``slope_xy``."""
    if len(slope_xy) == 0 or marks.count == 0:
        return []
    pts = np.asarray(slope_xy, float)

    def near(x, y):
        return float(np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y))) <= reach

    found = []
    dots = sum(near(x, y) for x, y in marks.dots)
    if dots:
        found.append(f"{dots} red dot{'s' if dots > 1 else ''}")
    labels = 0
    for x, y, w, h in marks.labels:
        cx = np.clip(pts[:, 0], x, x + w)
        cy = np.clip(pts[:, 1], y, y + h)
        labels += float(np.min(np.hypot(pts[:, 0] - cx, pts[:, 1] - cy))) <= reach
    if labels:
        found.append(f"{labels} label box{'es' if labels > 1 else ''} with red lettering")
    return found


def drawn_over_slope(m, img: np.ndarray, decode_factor: float, x_off: float, y_off: float):
    """The reason to refuse measurement ``m`` of colour image ``img`` (the measured frame:
    image pixel = (measurement pixel - offset) / decode_factor), or None.

    The slope is the measured profile above a tenth of the heap's height, between its toes
    and the apex; marks count when within 3 % of the heap's height of it (at least 4 px)."""
    if img is None or img.ndim != 3 or not m.profile_px or not m.height_px:
        return None
    bgr = img[..., :3]
    # first on every 4th pixel (a dot of the least area still covers ~15 of them): no red to
    # speak of (most photos), or a red scene (red grains, a red cloth, not a drawing: marks
    # are a sliver of the image), and nothing more is looked at
    coarse = red_mask(bgr[::4, ::4])
    n_red = 16 * int(np.count_nonzero(coarse))
    if n_red < _min_area(bgr.shape) or n_red > 2 * MAX_RED_FRACTION * bgr.shape[0] * bgr.shape[1]:
        return None
    red = red_mask(bgr)
    if red.mean() > MAX_RED_FRACTION:
        return None
    marks = find_marks(bgr, red)
    if marks.count < 2:
        return None
    prof = (np.asarray(m.profile_px, float) - [x_off, y_off]) / decode_factor
    (bx0, by0), (bx1, by1) = ((np.asarray(p, float) - [x_off, y_off]) / decode_factor
                              for p in m.base["points_px"])
    height = m.height_px / decode_factor
    # height above the base line of each profile point
    nx, ny = by0 - by1, bx1 - bx0
    norm = np.hypot(nx, ny)
    above = ((prof[:, 0] - bx0) * nx + (prof[:, 1] - by0) * ny) / norm
    if np.median(above) < 0:
        above = -above
    slope = prof[above > 0.1 * height]
    found = marks_on_slope(marks, slope, max(4.0, 0.03 * height))
    if sum(int(f.split()[0]) for f in found) < 2:
        return None
    return ("marks are drawn over the slope (" + ", ".join(found) + "): the outline follows "
            "the drawing, not the grains; measure a copy without the annotations")
