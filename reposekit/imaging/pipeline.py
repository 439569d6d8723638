"""The whole measurement: load, binarise, contour, base line, flanks, fits, quality gate.

:func:`measure` strings the steps of :mod:`reposekit.imaging` together and never
raises for a bad *image*: it returns a :class:`~reposekit.imaging.measurement.Measurement`
with ``ok=False`` and the reason. Invalid *options* raise ``ValueError`` (a usage error).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace

import cv2
import numpy as np

from .annotations import drawn_over_slope
from .baseline import BaseError, BaseLine, detect_base
from .binarize import binarize, parse_threshold
from .contour import clean_mask, select_heap, upper_profile
from .fit import line_clear_of_excursions, part_offsets, robust_line
from .flanks import EndsHighError, Flank, FlankError, departure_toe, find_flanks
from .load import ImageError, load_image, to_gray
from .measurement import FlankResult, Measurement, Segment
from .perspective import parse_points, rectify
from .quality import DEFAULT_LIMITS, MeasureError, check_flank, check_image, check_region
from .scene import (
    MIN_COLOUR_STEP,
    NARROW_STRIP,
    STRIP,
    edge_step,
    level_edges,
    level_lines,
    refine_profile,
    segment_scene,
)

__all__ = ["measure", "measure_image", "validate_options", "DEFAULTS", "FIT_RANGE"]

#: Why a bench scene's reading fails where the heap (or its shadow) reaches into the
#: margin strips (:func:`_try_scene` then reads the bands in narrower strips).
INTO_MARGINS = ("the heap or its cast shadow reaches into the picture's margins, where the "
                "bands beside it are read (the outer "
                f"{1 - STRIP[1][0]:.0%} of the width on each side, and the outer "
                f"{1 - NARROW_STRIP[1][0]:.0%} where read again): it cannot be told from them "
                "there; frame the heap with more of the table beside it")

#: The flank heights fitted by default (``fit_range="auto"``), by how the toe was found.
#: Where the toe is where the contour meets the base line, the lowest fifth is left out
#: (grains roll out onto the table there). Where it is where the outline leaves its
#: straight line (a bench scene, :func:`reposekit.imaging.flanks.departure_toe`), the
#: straight part reaches down to it: the fit then takes more of it, which cuts the
#: error the grains along the outline leave in the slope by a third (exact outlines of
#: heaps with grains of 0.5-0.9 % of the width: 0.17-0.19 deg mean, 0.7-0.9 deg worst
#: over 60 % of the height; 0.11-0.14 and 0.6 over 78 %; 0.11 and 0.33 over 84 %,
#: shadow scenes 0-59 in ideal contrast), stopping short of the rounded apex. Below
#: 6 % of the height the toe's own uncertainty (a few % of the flank) would bring in
#: the footprint's curve.
FIT_RANGE = {"base line": (0.2, 0.8), "straight flank": (0.06, 0.9)}

#: The part of a flank's angle error that no fit's residuals show (deg), for a heap 100
#: working pixels high, and how it falls with the height: ``OUTLINE_FLOOR_DEG * (100 /
#: height) ** OUTLINE_FLOOR_POWER`` is added in quadrature to the line fit's standard error.
#: Over 1300 generated flanks with known angles (bench and shadow scenes 400, 800 and 1600
#: px wide, `synth` side views) the fit's own standard error was honest for short, rough
#: outlines and too small by up to 2 times for long, smooth ones: the error does not
#: shrink below a floor with more points (the grains' arrangement and the outline's
#: placement tilt a line by what looks like a line, not scatter), and that floor falls
#: with the heap's height in pixels, less than in proportion. Both numbers are the
#: maximum-likelihood fit over all those flanks (docs/measurement.md).
OUTLINE_FLOOR_DEG = 0.15
OUTLINE_FLOOR_POWER = 0.7

#: The part of a flank's angle error that a faint outline adds (deg), on a bench scene's
#: flank whose outline steps up from the table and wall by 10 times their noise (the median
#: of its fitted window's steps, ``FlankResult.edge_step``), and how it grows as the step
#: falls: ``CONTRAST_FLOOR_DEG * (10 / step) ** CONTRAST_FLOOR_POWER``, added in quadrature.
#: Where the heap barely stands out, noise moves the outline by stretches that tilt a line
#: without scattering about it: over 4107 flanks of fresh generated bench scenes (2000-2059,
#: 6100-6399, 7100-7399, 8100-8399, 9000-9599, 10000-10599), those of the lowest eighth of
#: steps (under 13) erred 1.30-1.58 standard errors rms with the floor above alone (80-84 %
#: within two), the rest 0.77-1.06; 14 of the 15 flanks more than 1 deg off were among
#: them. Both numbers are the maximum-likelihood fit over those flanks
#: (docs/measurement.md).
CONTRAST_FLOOR_DEG = 0.16
CONTRAST_FLOOR_POWER = 1.85

DEFAULTS = {
    "threshold": "otsu", "polarity": "auto", "fit_range": "auto", "window": "fixed",
    "flanks": "auto", "roi": None, "scale": None, "perspective": None, "base": "auto",
    "work_size": 1200, "limits": None,
}


def _parse_pair(value, name, cast=float, n=2):
    if isinstance(value, str):
        parts = [p for p in value.replace(";", ",").split(",") if p.strip()]
        try:
            value = [cast(float(p)) for p in parts]
        except ValueError:
            raise ValueError(f"{name} must be {n} numbers separated by commas, not {value!r}"
                             ) from None
    value = tuple(value)
    if len(value) != n:
        raise ValueError(f"{name} must have {n} numbers, got {len(value)}")
    return value


def validate_options(**options) -> dict:
    """Check and normalise measurement options; raises ``ValueError`` with the reason."""
    unknown = set(options) - set(DEFAULTS)
    if unknown:
        raise ValueError(f"unknown measurement option(s): {', '.join(sorted(unknown))}")
    o = {**DEFAULTS, **{k: v for k, v in options.items() if v is not None}}
    parse_threshold(o["threshold"])
    if o["polarity"] not in ("auto", "dark", "light"):
        raise ValueError(f"polarity must be auto, dark or light, not {o['polarity']!r}")
    if isinstance(o["fit_range"], str) and o["fit_range"].strip() == "auto":
        o["fit_range"] = None  # by reading: see FIT_RANGE
    else:
        lo, hi = _parse_pair(o["fit_range"], "fit_range")
        if lo > 1.0 or hi > 1.0:  # given in percent
            lo, hi = lo / 100.0, hi / 100.0
        if not 0.0 <= lo < hi <= 1.0 or hi - lo < 0.1:
            raise ValueError(f"fit_range must be 'auto' or two fractions 0 <= lo < hi <= 1 "
                             f"at least 0.1 apart (e.g. 0.2,0.8), got {lo:g},{hi:g}")
        o["fit_range"] = (float(lo), float(hi))
    if o["window"] not in ("fixed", "search"):
        raise ValueError(f"window must be 'fixed' or 'search', not {o['window']!r}")
    if o["flanks"] not in ("auto", "both", "left", "right"):
        raise ValueError(f"flanks must be auto, both, left or right, not {o['flanks']!r}")
    if o["roi"] is not None:
        x, y, w, h = _parse_pair(o["roi"], "roi", int, 4)
        if w < 8 or h < 8 or x < 0 or y < 0:
            raise ValueError(f"roi must be x,y,width,height with a positive size, got {o['roi']}")
        o["roi"] = (x, y, w, h)
    if o["scale"] is not None:
        o["scale"] = float(o["scale"])
        if not o["scale"] > 0:
            raise ValueError(f"scale (mm per pixel) must be positive, got {o['scale']}")
    if o["perspective"] is not None:
        p = o["perspective"]
        o["perspective"] = parse_points(p) if isinstance(p, str) else np.asarray(
            p, float).reshape(4, 2)
    if o["base"] not in ("auto", "bottom", "ground"):
        raise ValueError(f"base must be auto, bottom or ground, not {o['base']!r}")
    o["work_size"] = int(o["work_size"])
    if o["work_size"] < 200:
        raise ValueError("work_size must be at least 200 pixels")
    o["limits"] = {**DEFAULT_LIMITS, **(o["limits"] or {})}
    return o


def measure(source, **options) -> Measurement:
    """Measure the angle of repose of the heap in one image.

    Parameters
    ----------
    source : str, os.PathLike or ndarray
        An image file (any format OpenCV reads; EXIF orientation honoured) or an
        array (gray, or RGB uint8 as a renderer gives it).
    threshold : {"otsu", "adaptive"} or float, default "otsu"
        Binarisation (see :func:`reposekit.imaging.binarize.binarize`).
    polarity : {"auto", "dark", "light"}, default "auto"
        Heap darker or lighter than the background.
    fit_range : (float, float) or "auto", default "auto"
        Heights of each flank fitted, as fractions from its toe to the apex.
        ``"auto"`` takes :data:`FIT_RANGE` of the reading: (0.2, 0.8) where the toe
        is where the contour meets the base line (grains roll out there), (0.06, 0.9)
        where it is where the outline leaves its straight line (a heap read standing
        on the level edges of a bench scene).
    window : {"fixed", "search"}, default "fixed"
        ``"search"`` picks, per flank, the window (at least 40 % of the height) of
        best straight-line fit instead of ``fit_range``.
    flanks : {"auto", "both", "left", "right"}, default "auto"
        Which flanks to measure; ``"auto"`` detects a single slope against a wall.
    roi : (x, y, width, height), optional
        Measure only this part of the image (pixel coordinates of the input).
    scale : float, optional
        Millimetres per pixel, to report the heap size in mm.
    perspective : array (4, 2) or "x1,y1,...,x4,y4", optional
        Corners of a rectangle in the plane of the heap profile; the image is
        rectified before measuring (pixel results then refer to the rectified view).
    base : {"auto", "bottom", "ground"}, default "auto"
        How the base line is found (see :func:`reposekit.imaging.baseline.detect_base`).
    work_size : int, default 1200
        Longest side of the image the contour is extracted at (larger images are
        decoded/reduced to it; results are reported in input pixels).
    limits : dict, optional
        Overrides of :data:`reposekit.imaging.quality.DEFAULT_LIMITS`.

    Returns
    -------
    Measurement
        ``ok`` False with ``error`` set when the image cannot be measured.

    Raises
    ------
    ValueError
        For invalid options (never for a bad image).
    """
    return measure_image(source, **options)[0]


def measure_image(source, **options) -> tuple[Measurement, np.ndarray | None]:
    """:func:`measure`, also returning the image in the measured frame (for overlays)."""
    o = validate_options(**options)
    path = None if isinstance(source, np.ndarray) else os.fspath(source)
    m = Measurement(path=path, options={k: v for k, v in o.items() if k != "limits"})
    img = None
    try:
        img = load_image(source, max_side=o["work_size"] if o["roi"] is None
                         and o["perspective"] is None else None)
        full = _full_size(source, img)
        decode_factor = full[0] / img.shape[1]
        img = _measure_into(m, img, decode_factor, o)
        m.ok = m.error is None
    except ImageError as exc:
        m.error = exc.reason
    except (MeasureError, BaseError, FlankError) as exc:
        m.error = str(exc)
    except Exception as exc:  # noqa: BLE001 - a batch must go on; say what happened
        m.error = f"internal error while measuring ({type(exc).__name__}: {exc})"
    if not m.ok:
        _clear_numbers(m)
    return m, img


def _full_size(source, img) -> tuple[int, int]:
    if isinstance(source, np.ndarray):
        return img.shape[1], img.shape[0]
    from .load import header_size
    with open(source, "rb") as fh:
        head = fh.read(1 << 16)
    size = header_size(head)
    if size is None:
        return img.shape[1], img.shape[0]
    w, h = size
    # EXIF rotation swaps the sides.
    if (w >= h) != (img.shape[1] >= img.shape[0]):
        w, h = h, w
    return w, h


def _clear_numbers(m: Measurement) -> None:
    for name in ("left_deg", "right_deg", "mean_deg", "left_se_deg", "right_se_deg",
                 "mean_se_deg"):
        setattr(m, name, None)
    m.ok = False
    m.flanks, m.segments, m.refused_flanks = {}, [], {}


def _unread(m: Measurement) -> Measurement:
    """A copy of ``m`` as before any reading filled it (no flanks), its warnings its own."""
    return replace(m, warnings=list(m.warnings), flanks={}, segments=[], refused_flanks={})


def _strip_posts(region_mask: np.ndarray) -> np.ndarray:
    # A frame or wall edge merged with the heap shows as a tall narrow strip reaching
    # the top border; opening with a wide horizontal element removes such strips.
    w = region_mask.shape[1]
    k = max(3, int(0.03 * w))
    return cv2.morphologyEx(region_mask.astype(np.uint8), cv2.MORPH_OPEN,
                            np.ones((1, k), np.uint8)) > 0


@dataclass
class _Reading:
    """What one way of reading the image found: the base line, the profile, the flanks."""

    base: BaseLine
    x: np.ndarray
    y: np.ndarray
    split: object
    border_left: bool
    border_right: bool
    roll_source: str
    warnings: list = field(default_factory=list)
    scene: dict = field(default_factory=dict)
    fit_range: tuple[float, float] = FIT_RANGE["base line"]
    #: Seed size (working pixels) where the reading knows it, and each profile point's
    #: step up from the background (scene evidence units: the background's noise is 1).
    grain_px: float | None = None
    step: np.ndarray | None = field(default=None, repr=False)
    #: Each profile point's step of the colour-and-hue evidence alone (no roughness).
    colour_step: np.ndarray | None = field(default=None, repr=False)
    #: A flank less certain than this (standard error, deg) is refused (None: no limit).
    max_se_deg: float | None = None
    #: Each profile point's image change where the gray threshold put the outline (gray
    #: levels per pixel over the image's contrast; the threshold's readings only).
    edge_change: np.ndarray | None = field(default=None, repr=False)


def _measure_into(m: Measurement, img: np.ndarray, decode_factor: float, o: dict):
    limits = o["limits"]
    if o["perspective"] is not None:
        img, _ = rectify(img, o["perspective"] / decode_factor)
    x_off = y_off = 0.0
    if o["roi"] is not None:
        x, y, w, h = (int(round(t / decode_factor)) for t in o["roi"])
        H, W = img.shape[:2]
        if x >= W or y >= H:
            raise MeasureError(f"the roi {o['roi']} lies outside the image "
                               f"({W}x{H} pixels)")
        img = img[y:min(H, y + h), x:min(W, x + w)]
        x_off, y_off = x * decode_factor, y * decode_factor
    gray = to_gray(img)
    H, W = gray.shape
    m.image_size = (int(round(W * decode_factor)), int(round(H * decode_factor)))
    f = min(1.0, o["work_size"] / max(H, W))
    size = (max(8, round(W * f)), max(8, round(H * f)))
    work = cv2.resize(gray, size, interpolation=cv2.INTER_AREA) if f < 1.0 else gray
    px = decode_factor * (W / work.shape[1])   # input pixels per working pixel

    # Long straight edges spanning the picture (table edges): a level reference.
    color = (cv2.resize(img, size, interpolation=cv2.INTER_AREA) if f < 1.0 else img
             ) if img.ndim == 3 else work
    lines, edges = level_lines(level_edges(color, limits["max_roll_deg"]))
    scene_error = scene_reading = None
    # Bands: between the level edges that bound them (not a thin line across one, the grout
    # of a tiled wall), at least 1 % of the height apart (a table edge's highlight is one
    # boundary, not a band).
    bounds = _band_boundaries(edges)
    bands = [e for i, e in enumerate(bounds)
             if i == 0 or e.y_left - bounds[i - 1].y_left > 0.01 * work.shape[0]]
    # (A gray picture too: without hue, and without telling a cast shadow from the heap by
    # its equal darkening of every channel, the bands still model what surrounds the heap,
    # where a threshold splits the picture at its strongest contrast.)
    is_scene = len(bands) >= 2 and o["base"] == "auto"
    scene_args = (color, edges, lines, o, limits, px, x_off, y_off)
    if is_scene:
        # Bands across the picture (wall, table top, its front, a cloth below): find the
        # heap as what stands on the table and differs from the bands.
        scene_reading, scene_error = _try_scene(m, *scene_args)
    if scene_error is not None or not is_scene:
        before = _unread(m)
        # One level edge only (the table top seen edge-on, the camera level with it, or a
        # table top of the wall's colour): read first by the threshold, as a side view on a
        # table edge; what stands on that edge may still be read as on a table.
        one_edge = len(bands) == 1 and o["base"] == "auto"
        try:
            reading = _read_binary(m, work, o, limits, px, lines, scene_error, edges,
                                   is_scene)
            if scene_error is not None and scene_reading is not None:
                _check_same_support(reading, scene_reading)
            m.warnings += reading.warnings
            _finish(m, reading, o, limits, px, x_off, y_off)
            # Read as standing on that edge, a heap with two flanks has its outline placed
            # by the colours on either side of it, where the threshold, one level for the
            # whole picture, moves it with the light across the heap (bench scenes seen
            # level: 0.14-0.19 deg mean against 0.06-0.10); that reading is kept where it
            # finds both flanks. It needs the margins clear of the heap, so a heap whose
            # toes the threshold found in them is not read so (side views of wide heaps: the
            # try would fail, at a quarter of a second). One slope against a wall by the
            # threshold but two flanks on the edge: there was no wall (the threshold lost the other
            # flank where the heap is of the wall's colour); a real wall stands out from the
            # bands too, and that reading then finds no second flank.
            threshold_mode = m.mode
            slope = threshold_mode != "both"
            if one_edge and o["flanks"] in ("auto", "both") and (
                    slope or _toes_clear_of_margins(reading, work.shape[1])):
                on_edge = _read_on_one_edge(m, before, scene_args, lambda r: r.mode == "both")
                if on_edge and slope:
                    wall = "left" if threshold_mode == "right" else "right"
                    m.warnings.append(
                        "one level edge across the picture: read as a heap standing on the "
                        "table, with two flanks (the gray threshold had found one slope against "
                        f"a wall on the {wall}, where the picture shows none)")
        except (MeasureError, BaseError, FlankError) as exc:
            if scene_error is None:
                if one_edge and _read_on_one_edge(m, before, scene_args, lambda r: True):
                    m.warnings.append("one level edge across the picture: read as a heap "
                                      "standing on the table, the gray threshold having "
                                      f"failed ({exc})")
                    return _after_reading(m, img, edges, px, x_off, y_off, decode_factor)
                raise
            # Both readings failed: the scene's reason first (the picture shows bands).
            raise MeasureError(f"{scene_error} (read as a heap standing on the table); by "
                               f"the gray threshold alone: {exc}") from None
    return _after_reading(m, img, edges, px, x_off, y_off, decode_factor)


def _band_boundaries(edges: list) -> list:
    """The level edges that bound bands (not the thin lines across one)."""
    return [e for e in edges if not e.line]


def _same_edge(e, other, tol: float = 3.0) -> bool:
    """Whether level edge ``e`` runs within ``tol`` px of ``other`` at both its ends (the
    same edge read in other strips)."""
    return bool(abs(e.y_left - other.y_at(e.x_left)) <= tol
                and abs(e.y_right - other.y_at(e.x_right)) <= tol)


def _toes_clear_of_margins(r: _Reading, width: int) -> bool:
    """Both toes of reading ``r``'s heap lie between the picture's margin strips (where a
    reading as a heap on a table reads the bands beside it)."""
    flanks = [fl for fl in (r.split.left, r.split.right) if fl is not None]
    xs = [float(r.base.to_image(fl.toe_u, fl.bed_v)[0]) for fl in flanks]
    return len(xs) == 2 and all(STRIP[0][1] * width < x < STRIP[1][0] * width for x in xs)


def _read_on_one_edge(m: Measurement, before: Measurement, scene_args, accept) -> bool:
    """Read ``m``'s picture again as a heap standing on its one level edge, from the state
    ``before`` the gray threshold's reading; keep it where it works and ``accept(m)`` holds,
    else restore ``m`` as it was."""
    kept = replace(m, warnings=list(m.warnings))
    m.__dict__.update(replace(before, warnings=list(before.warnings)).__dict__)
    _, error = _try_scene(m, *scene_args)
    if error is None and accept(m):
        return True
    m.__dict__.update(kept.__dict__)
    return False


def _try_scene(m: Measurement, color, edges, lines, o, limits, px, x_off, y_off):
    """Read the picture as a heap standing on a table; fill ``m`` if that works.

    Returns ``(reading, error)``: the scene reading (None if the heap was not found) and
    the reason it failed (None when ``m`` was filled).
    """
    first = None
    # (the bands are between the edges that bound them, not the thin lines across one)
    bounds = _band_boundaries(edges)
    # Where the heap or its shadow reaches into the margin strips, the bands are read again
    # in narrower strips nearer the picture's sides.
    for strip in (STRIP, NARROW_STRIP):
        if strip is NARROW_STRIP:
            # (the table's edges read there too: the heap's toe in the wider strips moves
            # the steps seen in them; an edge bounding bands in the wider strips may look a
            # line in the narrower ones, a table's front edge with its highlight)
            lines, narrow = level_lines(level_edges(color, limits["max_roll_deg"], strip))
            narrow = [e for e in narrow
                      if not e.line or any(_same_edge(e, b) for b in bounds)]
            if len(narrow) < len(bounds):
                break  # (not the same bands)
            bounds = narrow
        classes = segment_scene(color, bounds, lines, strip=strip)
        # The heap with whatever the cleaning joined to it; where that cannot be read and
        # the heap's mask had parts apart (an object standing beside the heap, its gap
        # closed by the cleaning), the largest part alone.
        masks = [classes.heap]
        alone = _largest_part(classes.heap)
        if alone is not None:
            masks.append(alone)
        for mask in masks:
            trial = _unread(m)
            reading = None
            try:
                reading = _read_scene(color, bounds, lines, o, limits, px, classes, mask)
                if strip is NARROW_STRIP:
                    (a, b), (c, d) = STRIP[0], NARROW_STRIP[0]
                    reading.warnings.append(
                        "the heap or its shadow reaches into the margin strips where the bands "
                        f"beside it are read (the outer {a:.0%}-{b:.0%} of the width on each "
                        "side): they were read in narrower strips nearer the picture's sides "
                        f"({c:.0%}-{d:.0%})")
                trial.warnings += reading.warnings
                _finish(trial, reading, o, limits, px, x_off, y_off)
            except (MeasureError, BaseError, FlankError) as exc:
                first = first or (reading, str(exc))
                continue
            m.__dict__.update(trial.__dict__)
            return reading, None
        if first[1] != INTO_MARGINS:
            break
    return first


def _beside_cut(u: np.ndarray, v: np.ndarray, floor: float = 0.1, rise: float = 0.2
                ) -> np.ndarray:
    """Which points of an upper outline (``u`` along the level, ``v`` up from it, in column
    order) belong to the widest thing standing on the table, where the outline comes down
    to the table (within ``floor`` of its span above its lowest point) between two things
    rising ``rise`` of it above that: the valleys' middles part them."""
    low, span = float(v.min()), float(np.ptp(v))
    keep = np.ones(v.size, bool)
    if span <= 0:
        return keep
    down = v < low + floor * span
    up = np.flatnonzero(v > low + rise * span)
    if up.size == 0:
        return keep
    # Runs of points down at the table strictly between points risen above it: valleys.
    edges = np.flatnonzero(np.diff(np.r_[0, down.astype(np.int8), 0]))
    cuts = [0]
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        if up[0] < a and up[-1] >= b:
            cuts.append((a + b) // 2)
    if len(cuts) == 1:
        return keep
    cuts.append(v.size)
    # (the widest part: a heap's footprint against a tube's or a box's)
    widths = [float(np.ptp(u[i:j])) if j > i else 0.0 for i, j in zip(cuts[:-1], cuts[1:],
                                                                      strict=True)]
    k = int(np.argmax(widths))
    keep[:] = False
    keep[cuts[k]:cuts[k + 1]] = True
    return keep


def _largest_part(mask: np.ndarray) -> np.ndarray | None:
    """The largest connected part of ``mask``; None where it has one part or none."""
    n, comp, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if n <= 2:
        return None
    return comp == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def _level_at_ends(lines, x: np.ndarray, y: np.ndarray) -> float:
    """The level lines' tilt (deg) between the ends of an outline ``(x, y)``: where a heap's
    outline meets the table at its sides, beside its toes."""
    return lines.roll_at(0.5 * (x[0] + x[-1]), 0.5 * (y[0] + y[-1]))


def _after_reading(m: Measurement, img, edges, px, x_off, y_off, decode_factor):
    """The level edges into the result, and the check for marks drawn over the slope."""
    m.base["level_edges"] = [
        {"roll_deg": e.roll_deg, "points_px": [[e.x_left * px + x_off, e.y_left * px + y_off],
                                               [e.x_right * px + x_off, e.y_right * px + y_off]],
         **({"line": True} if e.line else {})}
        for e in edges]
    _label_edges(m, px)
    drawn = drawn_over_slope(m, img, decode_factor, x_off, y_off)  # lines and labels on it
    if drawn:
        raise MeasureError(drawn)
    return img


def _label_edges(m: Measurement, px: float) -> None:
    """Name the class boundary each level edge is, from where it runs past the heap."""
    edges = m.base.get("level_edges") or []
    if not edges or not m.apex_px or not m.base.get("points_px"):
        return
    (bx0, by0), (bx1, by1) = m.base["points_px"]
    ax = m.apex_px[0]
    y_support = by0 + (ax - bx0) * (by1 - by0) / (bx1 - bx0 or 1.0)
    tol = 2.0 * px
    below = 0
    for e in sorted(edges, key=lambda e: e["points_px"][0][1] + e["points_px"][1][1]):
        (x0, y0), (x1, y1) = e["points_px"]
        y = y0 + (ax - x0) * (y1 - y0) / (x1 - x0 or 1.0)
        if e.get("line"):
            e["label"] = "line across a band"
        elif m.base.get("method") != "toes on level edges":
            e["label"] = "level edge"
        elif y < y_support - tol:
            e["label"] = "background | support surface"
        elif y <= y_support + tol:
            e["label"] = "support surface (edge-on)"
        else:
            e["label"] = "support front | below" if below == 0 else "below support"
            below += 1


def _read_binary(m, work, o, limits, px, lines, scene_error, edges, bands: bool
                 ) -> _Reading:
    """The heap as the region on its side of a gray threshold (the MATLAB steps);
    ``lines``: the level lines of the edges across the picture (or None); ``bands``: the
    picture shows bands across it (two level edges or more)."""
    warnings = []
    mask, binfo = binarize(work, o["threshold"], o["polarity"])
    m.binarization = binfo
    check_image(binfo["contrast"], limits)
    cleaned = clean_mask(mask)
    region = select_heap(cleaned)
    if region is not None and region.touches["top"]:
        stripped = select_heap(_strip_posts(region.mask))
        if stripped is not None and not stripped.touches["top"]:
            region = stripped
    warnings += check_region(region, work.shape, limits, px)
    if binfo["polarity_confidence"] < 0.3 and o["polarity"] == "auto":
        warnings.append("heap/background polarity is uncertain (the image border is mixed); "
                        "set polarity='dark' or 'light' if the result looks wrong")

    base = detect_base(region.mask, method=o["base"], max_roll_deg=limits["max_roll_deg"])
    if base.method == "image-bottom":
        warnings.append("no supporting surface visible beside the heap (it runs off the image "
                        "bottom): heights and angles are taken against the image rows")
    if abs(base.roll_deg) > limits["warn_roll_deg"]:
        warnings.append(f"the base line is tilted {base.roll_deg:+.1f} deg to the image rows")
    if lines is not None:
        warnings += _base_against_level(base, lines.roll_at(base.x0, base.y0), bands, limits)
    suspect = bool(scene_error) and _on_level_edge(base, edges, work.shape)
    if suspect:
        # The picture shows bands, the heap could not be told from them, and the base line
        # from the threshold alone runs along one of them: it may be the table's front
        # edge. Refuse below unless the heap's toes rest on it.
        warnings.append("the picture shows level bands across it (table edges) but the heap "
                        f"could not be separated from them ({scene_error}); measured from "
                        "the gray threshold")

    x, y = upper_profile(region.mask)
    u, v = base.to_base(x, y)
    above = v > -2.0
    x, y, u, v = x[above], y[above], u[above], v[above]
    # Which end of the profile is at the image border (left/right in the image).
    border_left = bool(x.size and x.min() <= 0)
    border_right = bool(x.size and x.max() >= work.shape[1] - 1)
    split = find_flanks(u, v, flanks=o["flanks"], border_left=border_left,
                        border_right=border_right)
    if suspect:
        _check_toes_on_base(split, base, limits)
    source = "heap base" if base.method in ("bottom", "ground") else "image rows"
    # (where the heap could not be told from the bands, its flanks must be as certain as
    # those of a heap read on the table: the threshold's outline may follow a band's edge)
    return _Reading(base, x, y, split, border_left, border_right, source, warnings,
                    fit_range=o["fit_range"] or FIT_RANGE["base line"],
                    max_se_deg=limits["max_scene_se_deg"] if suspect else None,
                    edge_change=_edge_change(work, x, y, binfo["contrast"],
                                             v > 0.02 * max(float(v.max(initial=0.0)), 1.0)))


def _edge_change(work: np.ndarray, x: np.ndarray, y: np.ndarray, contrast: float,
                 where: np.ndarray) -> np.ndarray:
    """How fast the image changes where the threshold put each outline point: the gray
    gradient (1 px blur, its largest within a pixel) over the image's contrast, at the
    points ``where`` (the heap above its base line; infinite at the others).

    At a heap's edge it is a large part of the contrast per pixel; where the outline
    runs out into a soft shadow on the wall or a gradient of the background at the
    threshold's own level, a few per cent.
    """
    # (read on an 11 x 11 patch around each point, not by filtering the whole picture:
    # that took a fifth of a 12 MP measurement)
    out = np.full(len(x), np.inf)
    if not np.any(where):
        return out
    k = cv2.getGaussianKernel(7, 1.0).ravel().astype(np.float32)
    xi = np.clip(np.round(x[where]).astype(int), 0, work.shape[1] - 1)
    yi = np.clip(np.round(y[where]).astype(int), 0, work.shape[0] - 1)
    padded = np.pad(work.astype(np.float32), 5, mode="reflect")
    off = np.arange(11)
    p = padded[(yi[:, None] + off)[:, :, None], (xi[:, None] + off)[:, None, :]]
    p = sum(k[t] * p[:, t:t + 5, :] for t in range(7))          # blurred down the rows
    p = sum(k[t] * p[:, :, t:t + 5] for t in range(7))          # ... and along them: 5 x 5
    smooth = (p[:, :-2] + 2 * p[:, 1:-1] + p[:, 2:])              # Sobel, / 8: per pixel
    gx = (smooth[:, :, 2:] - smooth[:, :, :-2]) / 8.0
    smooth = (p[:, :, :-2] + 2 * p[:, :, 1:-1] + p[:, :, 2:])
    gy = (smooth[:, 2:] - smooth[:, :-2]) / 8.0
    mag = np.hypot(gx, gy).reshape(len(xi), -1).max(axis=1)    # largest within a pixel
    out[where] = mag / max(float(contrast), 1e-6)
    return out


def _check_same_support(binary: _Reading, scene: _Reading) -> None:
    """Refuse a threshold base line far from the toes the scene reading found.

    When the scene reading found the heap standing on the table (at least half as high as
    the threshold's region) but could not measure it, the gray threshold's reading stands
    only if its base line runs through the same toes (not, say, along the table's front
    edge).
    """
    apex_x, apex_y = scene.base.to_image(scene.split.apex_u, scene.split.apex_v)
    _, v_apex = binary.base.to_base(apex_x, apex_y)
    _, v_toes = binary.base.to_base(scene.base.x0, scene.base.y0)
    height = max(scene.split.apex_v, 1e-9)
    if height < 0.5 * binary.split.apex_v:
        return  # the scene reading found something small: no evidence against the threshold
    if abs(float(v_toes)) > 0.25 * height or abs(float(v_apex) - height) > 0.25 * height:
        raise MeasureError(
            f"the base line of the gray threshold lies {abs(float(v_toes)) / height:.0%} of "
            "the heap's height away from the toes the heap stands on (probably along the "
            "table's front edge)")


def _base_against_level(base, roll_ref: float, bands: bool, limits) -> list[str]:
    """Check a base line fitted under the heap against the level edges across the picture.

    Where they disagree by more than ``max_base_disagree_deg`` one of them is not level.
    Seen from above the table a heap's bottom follows its footprint's curve (half of it
    under one slope against a wall), so the line is refused where the picture shows bands
    (``bands``: a wall, a table top, its front; they are the level reference). A single
    edge (a side view's floor or table edge, or a table's front alone) is level within
    about a degree (loose grains on it, a toe in a margin strip move it by that much: 0.9
    deg at worst in 800 generated side views), and the threshold's line under the heap
    within a few tenths, unless it followed something else: half a footprint's curve, a
    shadow on the wall that the threshold took in with the heap. So there a disagreement
    over ``max_base_edge_lean_deg`` is the line's, and it is refused; a smaller one warns.
    """
    lean = base.roll_deg - roll_ref
    if abs(lean) <= limits["max_base_disagree_deg"]:
        return []
    if base.method in ("bottom", "ground") and (
            bands or abs(lean) > limits["max_base_edge_lean_deg"]):
        limit = limits["max_base_disagree_deg" if bands else "max_base_edge_lean_deg"]
        where = "the level edges" if bands else "the long straight edge"
        raise MeasureError(
            f"the gray threshold's base line under the heap leans {lean:+.1f} deg from "
            f"{where} across the picture (limit {limit:g}): it is not the line the heap "
            "stands on, and the flanks would be off by that much")
    return [f"the base line under the heap ({base.roll_deg:+.2f} deg) and the long straight "
            f"edge across the picture ({roll_ref:+.2f} deg) disagree"]


def _on_level_edge(base, edges, shape) -> bool:
    """Whether the base line runs along one of the level edges (a table edge)."""
    x = np.array([0.25, 0.75]) * shape[1]
    return any(np.abs(base.y_at(x) - e.y_at(x)).max() < max(2.0, 0.01 * shape[0])
               for e in edges)


def _check_toes_on_base(split, base, limits) -> None:
    """Refuse a base line that the heap's toes do not rest on."""
    for side in ("left", "right"):
        fl = getattr(split, side)
        if fl is None:
            continue
        sel = fl.window(0.5, 0.9)
        if sel.sum() < 5:
            continue
        fit = robust_line(fl.u[sel], fl.v[sel])
        toe = departure_toe(fl, fit.slope)
        if toe.bed_v > limits["max_toe_above_base"] * split.apex_v:
            raise MeasureError(
                f"the {side} flank leaves its straight line {toe.bed_v / split.apex_v:.0%} "
                "of the heap height above the base line found: that line is not what the "
                "heap stands on (probably the table's front edge), and the heap could not "
                "be separated from the table")


def _read_scene(color, edges, lines, o, limits, px, classes, mask: np.ndarray
                ) -> _Reading:
    """The heap as what differs from the level bands (``classes``, of
    :func:`segment_scene`), its shadow cut away; ``mask``: the heap's mask of ``classes``, or
    its largest part alone (a thing beside the heap left out)."""
    region = select_heap(clean_mask(mask))
    if region is None or region.area_fraction < 0.002:
        raise MeasureError("no heap found on the table: nothing between the picture's margins "
                           "differs from the level bands seen at its sides")
    warnings = check_region(region, color.shape[:2], limits, px)
    if mask is not classes.heap:
        warnings.append("something standing apart from the heap on the table, joined to it "
                        "by the mask's cleaning, was left out: the heap is read alone")
    w = color.shape[1]
    strip = classes.strip
    if region.bbox[0] <= int(strip[0][1] * w) + 1 or region.bbox[2] >= int(strip[1][0] * w) - 2:
        raise MeasureError(INTO_MARGINS)
    # A provisional base along the level edges through the ends of the upper contour
    # (where the heap's outline meets the table at its sides).
    x, y = upper_profile(region.mask)
    y, step = refine_profile(x, y, classes.evidence, classes.grain_px, return_step=True,
                             residual=classes.residual, background=classes.background,
                             residual_noise=classes.residual_noise,
                             band_rows=np.array([e.y_at(x) for e in edges]))
    colour_step = edge_step(x, y, classes.colour_evidence, classes.grain_px)
    # Something standing beside the heap on the table, its gap to the heap bridged in the
    # mask (loose seeds, a shadow): the outline comes down to the table between them.
    keep = _beside_cut(*BaseLine(0.0, 0.0, _level_at_ends(lines, x, y), "level edges"
                                 ).to_base(x, y))
    if not keep.all():
        x, y, step, colour_step = x[keep], y[keep], step[keep], colour_step[keep]
        warnings.append("something standing on the table beside the heap, its outline apart "
                        "from the heap's where it comes down to the table between them, was "
                        "left out: the heap is read alone")
    # The level where the heap stands (where the table's edges converge, it changes down
    # the picture).
    roll_ref = _level_at_ends(lines, x, y)
    if not lines.parallel:
        warnings.append(
            f"the table's edges converge (their tilts differ by {lines.spread_deg:.1f} deg "
            "across the picture: the camera is turned about the vertical, not square to the "
            f"table): the level is taken where the heap stands, {roll_ref:+.2f} deg")
    probe = BaseLine(0.0, 0.0, roll_ref, "level edges")
    pu, pv = probe.to_base(x, y)
    n_end = max(2, int(0.05 * x.size))
    order = np.argsort(pu)
    ends = {"left": pv[order[:n_end]].min(), "right": pv[order[-n_end:]].min()}
    border_left = bool(x.min() <= 0)
    border_right = bool(x.max() >= color.shape[1] - 1)

    def split_on(v_end, flanks):
        ox, oy = probe.to_image(0.0, v_end)
        base = BaseLine(float(ox), float(oy), roll_ref, "level edges")
        u, v = base.to_base(x, y)
        return base, u, v, find_flanks(u, v, flanks=flanks, border_left=border_left,
                                       border_right=border_right)

    # (a flank asked for by name stands against a wall on the other side, whose end is
    # not on the table)
    try:
        base0, u, v, split = split_on(ends.get(o["flanks"],
                                               0.5 * (ends["left"] + ends["right"])), o["flanks"])
    except EndsHighError:
        # (a heap on a table has walls at both ends only in a container: what the outline
        # runs into is most often standing beside it, joined to it in the picture)
        raise FlankError("no flank found on the heap standing on the table: its outline ends "
                         "high on both sides, where it runs into something standing beside it "
                         "(the lifted cylinder, joined to the heap by strewn seeds or a "
                         "shadow) or the walls of a container; set it further from the heap "
                         "or leave it out of the picture (--roi)") from None
    if o["flanks"] == "auto" and split.mode != "both" and split.wall_top_v is not None:
        # A wall standing above the heap, the flank rising to its face (a box's): one slope
        # against it, on the table where that flank ends.
        base0, u, v, split = split_on(ends[split.mode], split.mode)
    elif o["flanks"] == "auto" and split.mode != "both":
        # A heap standing free on the table has two flanks; a side ending high is an
        # outline broken where the heap was not told from the table (a wall standing
        # above the heap is seen as such, above). Read it as two flanks, for the gates
        # below to judge the broken one; refuse where even that finds none.
        wall = "left" if split.mode == "right" else "right"
        try:
            split = find_flanks(u, v, flanks="both", border_left=border_left,
                                border_right=border_right)
        except FlankError:
            raise FlankError(f"the {wall} side of the heap standing on the table ends high, "
                             "with no flank: its outline was not told from the table there "
                             "(for one slope against a wall, ask for its flank by name)"
                             ) from None
    # The toes: where each flank leaves its straight line (seen from above the table the
    # footprint's outline continues below them). Two passes: from the upper flank, then
    # from the fitting window between that toe and the apex.
    fit_range = o["fit_range"] or FIT_RANGE["straight flank"]
    toes = {}
    for side in ("left", "right"):
        fl = getattr(split, side)
        if fl is None:
            continue
        lo, hi = 0.6, 0.88
        for _ in range(3):
            sel = fl.window(lo, hi)
            if sel.sum() < 5:
                break
            fit = robust_line(fl.u[sel], fl.v[sel])
            fl = departure_toe(fl, fit.slope, smooth=max(5, int(round(3 * classes.grain_px))))
            lo, hi = fit_range
        toes[side] = fl
    if not toes:
        raise FlankError("no flank found on the heap standing on the table")
    # The support line: through the toes, along the level edges.
    v_support = float(np.mean([fl.bed_v for fl in toes.values()]))
    ox, oy = base0.to_image(0.0, v_support)
    base = BaseLine(float(ox), float(oy), roll_ref, "toes on level edges", 0.0,
                    len(toes))
    shifted = {}
    for side, fl in toes.items():
        shifted[side] = replace(fl, v=fl.v - v_support, vs=fl.vs - v_support,
                                bed_v=fl.bed_v - v_support, apex_v=fl.apex_v - v_support)
    split = replace(split, left=shifted.get("left"), right=shifted.get("right"),
                    apex_v=split.apex_v - v_support)
    keep = v - v_support > -2.0
    x, y, step, colour_step = x[keep], y[keep], step[keep], colour_step[keep]
    if len(toes) == 2:
        lt, rt = toes["left"], toes["right"]
        tilt = float(np.degrees(np.arctan2(rt.bed_v - lt.bed_v, rt.toe_u - lt.toe_u)))
        if abs(tilt) > limits["max_toe_tilt_deg"]:
            warnings.append(f"the line through the two toes is tilted {tilt:+.1f} deg from the "
                            "table's edges (a heap higher on one side, or a toe hidden)")
    scene = {"classes": classes, "edges": edges, "toe_line_deg": None}
    # A cast shadow reaches out beyond a toe (a rim of dark pixels under the heap is not one).
    cols = classes.shadow.sum(axis=0)
    xt = [float(base0.to_image(fl.toe_u, fl.bed_v)[0]) for fl in toes.values()]
    beyond = {"left": int(cols[: max(0, int(min(xt)))].sum()),
              "right": int(cols[int(max(xt)) + 1:].sum())}
    side = max(beyond, key=beyond.get)
    if beyond[side] > 0.01 * region.area:
        warnings.append(f"a cast shadow on the table beside the {side} toe was separated from "
                        "the heap (same colour as the table, darker): the contour ends at the "
                        "heap's toe")
        scene["shadow_side"] = side
    return _Reading(base, x, y, split, border_left, border_right, "level edges", warnings,
                    scene, fit_range, classes.grain_px, step, colour_step=colour_step)


def _finish(m: Measurement, r: _Reading, o, limits, px, x_off, y_off) -> None:
    """Fit the flanks of a reading and fill the measurement."""
    base, split, x, y = r.base, r.split, r.x, r.y
    height = split.apex_v
    if height < limits["min_height_px"]:
        raise MeasureError(f"the heap is only {height * px:.0f} px high in the image "
                           "(too small to measure)")
    m.warnings += split.notes
    for side, bl in (("left", r.border_left), ("right", r.border_right)):
        fl = getattr(split, side)
        # A table band running off the frame is normal; a bed of grains doing so is noted.
        if fl is not None and fl.toe_cut:
            m.warnings.append(f"the image border cuts the {side} flank near its toe")
        elif bl and fl is not None and fl.bed_v > 0.03 * height:
            m.warnings.append(f"the deposit reaches the {side} image border (a bed of grains "
                              "beyond the toe; the flank itself is inside the image)")

    def to_img(uu, vv):
        xi, yi = base.to_image(uu, vv)
        return (np.asarray(xi) * px + x_off, np.asarray(yi) * px + y_off)

    failures, left_out = {}, {}
    for side in ("left", "right"):
        fl = getattr(split, side)
        if fl is None:
            continue
        fl = _shifted_to_one_line(fl, r, o, limits)
        res, reason, warns, left_out[side] = _fit_flank(fl, r.fit_range, o, limits, height,
                                                         px, to_img, r.grain_px)
        m.warnings += warns
        if reason:
            failures[side] = reason
            continue
        off_edge = _off_edge(fl, res, r, limits)
        if off_edge > limits["max_threshold_off_edge"]:
            failures[side] = (
                f"the {side} flank's outline at the gray threshold runs where the image barely "
                f"changes along {off_edge:.0%} of its fitted length (under "
                f"{limits['min_threshold_edge']:.0%} of the contrast per pixel; limit "
                f"{limits['max_threshold_off_edge']:.0%}): off the heap's edge, out into a "
                "shadow or a gradient of the background at the threshold's level")
            continue
        if r.max_se_deg is not None and res.fit_se_deg > r.max_se_deg:
            failures[side] = (
                f"the {side} flank, read by the gray threshold where the heap could not be "
                f"told from the picture's bands, is uncertain by {res.fit_se_deg:.2f} deg "
                f"(its line fit's standard error, limit {r.max_se_deg:g} as for a heap read "
                "on the table): "
                "its outline there may be a band's edge, not the heap's")
            continue
        m.flanks[side] = res
    _add_contrast_floor(m.flanks, split, r)
    if r.roll_source == "level edges":
        failures |= _untraced_flanks(m.flanks, split, r, limits, height, px, left_out)
    _keep_one_flank(m, split, r, failures, o, limits)
    for res in m.flanks.values():
        m.segments += res.segments

    m.mode = split.mode if not m.refused_flanks else next(iter(m.flanks))
    lf, rf = m.flanks.get("left"), m.flanks.get("right")
    m.left_deg, m.right_deg = (lf.deg if lf else None), (rf.deg if rf else None)
    m.left_se_deg, m.right_se_deg = (lf.se_deg if lf else None), (rf.se_deg if rf else None)
    degs = [f.deg for f in (lf, rf) if f]
    ses = [f.se_deg for f in (lf, rf) if f]
    m.mean_deg = float(np.mean(degs))
    m.mean_se_deg = float(np.sqrt(np.sum(np.square(ses))) / len(ses))
    for f in (lf, rf):
        if f and f.curved:
            m.warnings.append(
                f"{f.side} flank is curved (its upper half is {f.curvature_deg:+.1f} deg "
                "steeper than its lower half): a single straight line misreports it; "
                "toe/middle/top (" + ", ".join(f"{s.part} {s.deg:.1f}" for s in f.segments) + ")")
    if lf and rf and abs(lf.deg - rf.deg) > 8:
        m.warnings.append(f"the flanks differ by {abs(lf.deg - rf.deg):.1f} deg")

    m.height_px = float(height * px)
    toes = [getattr(split, s).toe_u for s in ("left", "right") if getattr(split, s)]
    if split.mode == "both":
        width = abs(toes[1] - toes[0])
    else:
        wall_u = split.u_max if split.mode == "left" else split.u_min
        width = abs(wall_u - toes[0])
    m.width_px = float(width * px)
    ax, ay = to_img(split.apex_u, split.apex_v)
    m.apex_px = (float(ax), float(ay))
    m.roll_deg = float(base.roll_deg)
    # (from toe to toe, or to the wall, on the level edges; under the whole heap otherwise)
    ends = toes if split.mode == "both" else [toes[0], wall_u]
    lo_u, hi_u = (min(ends), max(ends)) if r.roll_source == "level edges" else (
        split.u_min, split.u_max)
    bx, by = to_img(np.array([lo_u, hi_u]), np.zeros(2))
    m.base = {"method": base.method, "roll_deg": base.roll_deg, "rms_px": base.rms_px * px,
              "points_px": [[float(bx[0]), float(by[0])], [float(bx[1]), float(by[1])]],
              "roll_source": r.roll_source, "roll_is": _ROLL_IS[r.roll_source]}
    if r.scene:
        _scene_result(m, r, px, x_off, y_off)
    if o["scale"]:
        m.scale_mm_per_px = o["scale"]
        m.height_mm = m.height_px * o["scale"]
        m.width_mm = m.width_px * o["scale"]
    step = max(1, x.size // 2000)
    m.profile_px = np.column_stack([x[::step] * px + x_off, y[::step] * px + y_off]).round(
        2).tolist()


def _off_edge(fl: Flank, res: FlankResult, r: _Reading, limits) -> float:
    """Share of a flank's fitted outline where the image barely changes (the gray
    threshold's readings; 0 for others)."""
    if r.edge_change is None:
        return 0.0
    sel, xi = _window_columns(fl, res, r)
    if not sel.any():
        return 0.0
    return float(np.mean(np.interp(xi, r.x, r.edge_change) < limits["min_threshold_edge"]))


def _window_columns(fl: Flank, res: FlankResult, r: _Reading):
    """A flank's points in its fitted window, and their image columns (where the reading's
    per-profile-point arrays are read)."""
    sel = fl.window(*res.fit_range)
    xi, _ = r.base.to_image(fl.u[sel], fl.v[sel])
    return sel, xi


def _keep_one_flank(m: Measurement, split, r: _Reading, failures: dict, o, limits) -> None:
    """Raise for the flanks that failed, unless one of a heap's two may stand alone.

    A heap standing on the table, its base line's direction from the table's edges (not
    from the heap): with one flank refused, the other's angle does not depend on it. But
    a picture where one flank could not be told from the table is a hard one for the
    other too (over 570 generated bench scenes, such lone flanks erred 0.42 deg on mean,
    against 0.2 beside a second flank), so it stands alone only when traced more certainly
    than the gate for a flank beside another asks (``max_scene_lone_se_deg``, 0.3 deg
    against 0.4). With ``flanks="auto"`` that flank is then reported
    alone, the other's reason kept in ``m.refused_flanks`` and warned;
    ``flanks="both"`` asks for both and is refused.
    """
    if not failures:
        return
    kept = [s for s in m.flanks if s not in failures]
    if (split.mode == "both" and o["flanks"] == "auto" and r.roll_source == "level edges"
            and len(kept) == 1):
        (side, reason), = failures.items()
        lone = m.flanks[kept[0]]
        if lone.fit_se_deg <= limits["max_scene_lone_se_deg"]:
            m.flanks.pop(side, None)
            m.refused_flanks = {side: reason}
            m.warnings.append(f"only the {kept[0]} flank was measured; the {side} one was "
                              f"refused: {reason}")
            return
        failures[kept[0]] = (
            f"the {kept[0]} flank alone is not certain enough to stand for the heap "
            f"(its line fit's standard error {lone.fit_se_deg:.2f} deg, limit "
            f"{limits['max_scene_lone_se_deg']:g} for a flank whose other one was refused)")
    raise MeasureError("; ".join(failures.values()))


#: What ``roll_deg`` is, by where the base line's direction came from.
_ROLL_IS = {
    "level edges": "the camera's roll: the tilt of the table's edges, level lines spanning "
                   "the picture (where they converge, a camera turned about the vertical, "
                   "their tilt where the heap stands)",
    "heap base": "the tilt of the heap's base line to the image rows (no level edge seen "
                 "across the picture: the camera's roll only if that line is level)",
    "image rows": "zero by assumption: no supporting surface was seen",
}


def _scene_result(m: Measurement, r: _Reading, px, x_off, y_off) -> None:
    """Scene classes for the overlay: outlines of the heap and shadow, the level edges."""
    classes = r.scene["classes"]

    def outline(mask):
        cs, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL,
                                 cv2.CHAIN_APPROX_SIMPLE)
        return [(c.reshape(-1, 2) * px + [x_off, y_off]).round(1).tolist()
                for c in cs if cv2.contourArea(c) >= 4]

    m.scene = {"classes": ["background", "support surface", "below support", "heap",
                           "cast shadow"],
               "shadow_px": outline(classes.shadow), "shadow_side": r.scene.get("shadow_side"),
               "class_fractions": {name: float(np.mean(classes.label == k)) for k, name in
                                   enumerate(("background", "support surface", "below support",
                                              "heap", "cast shadow"))}}


def _window(fl: Flank, fit_range, o: dict, limits: dict) -> tuple[float, float]:
    if o["window"] == "fixed":
        return fit_range
    best, best_score = fit_range, np.inf
    for lo in np.arange(0.05, 0.45, 0.05):
        for hi in np.arange(lo + 0.4, 0.951, 0.05):
            sel = fl.window(lo, hi)
            if sel.sum() < limits["min_points"]:
                continue
            fit = robust_line(fl.u[sel], fl.v[sel])
            # Best straight line: lowest rms, mildly favouring longer windows.
            score = fit.rms_px / np.sqrt(hi - lo)
            if score < best_score:
                best, best_score = (round(float(lo), 2), round(float(hi), 2)), score
    return best


def _untraced_flanks(flanks: dict, split, r: _Reading, limits, height, px,
                     left_out: dict) -> dict[str, str]:
    """Why flanks read against bands of similar colour were not traced cleanly (if so).

    There a ragged outline (its scatter a large part of the heap's height, or enough to
    leave the angle uncertain by most of a degree), or one that barely stands out from
    the table and wall, means the heap was not told from them (not that the heap is
    rough): refuse rather than report it. So does a line that rests on one half of its
    window only, the other half's outline left out as stretches off it: the angle would
    be that of half a flank, and the straightness of the whole was not seen (near the
    apex, half of the upper half must hold); and one whose
    halves differ by over 10 deg in angle, well beyond their standard errors (a heap's
    own bend is a few degrees; such a bend is a stretch of outline traced on something else).
    Nor is a flank traced where, over more than ``max_scene_weak_edge`` of its window, its
    outline barely steps up from the bands or left its line as a stretch left out of the fit
    (``left_out``: each flank's points so left out, from :func:`_fit_flank`); nor one told
    from them by its texture alone over more than ``max_scene_texture_only`` (its colour and
    hue stepping by under ``scene.MIN_COLOUR_STEP`` times their noise): a heap of the
    table's colour, whose outline is a guess.
    """
    reasons = {}
    for side, res in flanks.items():
        rel = res.rms_px / (height * px)
        if rel > limits["max_scene_rel_rms"]:
            reasons[side] = (
                f"the {side} flank's outline could not be traced cleanly against the table "
                f"and wall (fit rms {rel:.1%} of the heap height, limit "
                f"{limits['max_scene_rel_rms']:.1%}): the heap is too close to them in "
                "colour and texture")
            continue
        if res.fit_se_deg > limits["max_scene_se_deg"]:
            reasons[side] = (
                f"the {side} flank's outline, traced against the table and wall, scatters so "
                f"that its angle is uncertain by {res.fit_se_deg:.2f} deg (its line fit's "
                f"standard error, limit {limits['max_scene_se_deg']:g}): the heap is too close "
                "to them in colour and texture")
            continue
        half = min(res.fitted_share) if res.fitted_share else 1.0
        if half < limits["min_scene_half_fitted"]:
            which = "lower" if res.fitted_share[0] <= res.fitted_share[1] else "upper"
            reasons[side] = (
                f"the {side} flank's line rests on only {half:.0%} of the points in the {which} "
                f"half of its fitted window (limit {limits['min_scene_half_fitted']:.0%}; the "
                "rest left the line and was left out): its outline was lost there against the "
                "table and wall, and the angle would be that of half a flank")
            continue
        # Near the toe, stretches of outline are often left out (a shadow's rim, grains of the
        # table's colour) and the line still holds; near the apex that is rare, and where
        # half of it is gone the outline was lost there.
        upper = res.fitted_share[1] if res.fitted_share else 1.0
        if upper < limits["min_scene_upper_fitted"]:
            reasons[side] = (
                f"the {side} flank's line rests on only {upper:.0%} of the points in the upper "
                f"half of its fitted window (limit {limits['min_scene_upper_fitted']:.0%}; the "
                "rest left the line and was left out): its outline was lost near the apex "
                "against the table and wall")
            continue
        bend = res.curvature_deg
        if (np.isfinite(bend) and abs(bend) > limits["max_scene_bend_deg"]
                and abs(res.curvature_t) > limits["max_scene_bend_t"]):
            reasons[side] = (
                f"the {side} flank's outline bends by {bend:+.1f} deg between its lower and "
                f"upper half ({abs(res.curvature_t):.0f} standard errors; limit "
                f"{limits['max_scene_bend_deg']:g} deg): traced against the table and wall, "
                "such a bend is the outline lost on part of the flank (a shadow's rim, a patch "
                "of the table's colour), and a straight line through it would be degrees off")
            continue
        if r.step is None:
            continue
        fl = getattr(split, side)
        sel, xi = _window_columns(fl, res, r)
        weak = np.interp(xi, r.x, r.step) < limits["min_scene_edge_step"]
        out = left_out[side][sel]
        untraced = float(np.mean(weak | out))
        if untraced <= limits["max_scene_weak_edge"]:
            if r.colour_step is None:
                continue
            # (a heap of the table's colour and hue, told by its texture alone: its rim
            # grains are of the table's tone, and the outline runs inside or outside them)
            texture = float(np.mean(np.interp(xi, r.x, r.colour_step) < MIN_COLOUR_STEP))
            if texture > limits["max_scene_texture_only"]:
                reasons[side] = (
                    f"the {side} flank's outline differs from the table and wall by its "
                    f"texture alone along {texture:.0%} of its fitted length (its colour and "
                    f"hue within {MIN_COLOUR_STEP:g} times their noise; limit "
                    f"{limits['max_scene_texture_only']:.0%}): the heap is of their colour "
                    "there, and its outline a guess")
            continue
        faint = (f"stands out from the table and wall by less than "
                 f"{limits['min_scene_edge_step']:g} times their noise along")
        limit = f"limit {limits['max_scene_weak_edge']:.0%}"
        if out.any():
            # (a stretch off the line is outline traced on something else: not traced either)
            reasons[side] = (
                f"the {side} flank's outline was not traced along {untraced:.0%} of its "
                f"fitted length ({limit}): it {faint} {weak.mean():.0%}, and left its line "
                f"(left out of the fit) along {out.mean():.0%}: the heap is too close to the "
                "table and wall in colour and texture to trace")
        else:
            reasons[side] = (
                f"the {side} flank's outline {faint} {untraced:.0%} of its fitted length "
                f"({limit}): the heap is too close to them in colour and texture to trace")
    return reasons


def outline_floor_deg(height: float) -> float:
    """The floor of a flank's standard error (deg) on a heap ``height`` working pixels high
    (see :data:`OUTLINE_FLOOR_DEG`)."""
    return OUTLINE_FLOOR_DEG * (100.0 / max(height, 1.0)) ** OUTLINE_FLOOR_POWER


def contrast_floor_deg(step: float) -> float:
    """The standard error (deg) a bench scene's flank gains from an outline that steps up
    from the table and wall by ``step`` times their noise (see :data:`CONTRAST_FLOOR_DEG`)."""
    return CONTRAST_FLOOR_DEG * (10.0 / max(step, 1.0)) ** CONTRAST_FLOOR_POWER


def _add_contrast_floor(flanks: dict, split, r: _Reading) -> None:
    """Note each flank's edge step over its fitted window and widen its standard error by
    :func:`contrast_floor_deg` of it (readings that measured the step: bench scenes)."""
    if r.step is None:
        return
    for side, res in flanks.items():
        _, xi = _window_columns(getattr(split, side), res, r)
        if xi.size == 0:
            continue
        res.edge_step = float(np.median(np.interp(xi, r.x, r.step)))
        res.se_deg = float(np.hypot(res.se_deg, contrast_floor_deg(res.edge_step)))


#: A flank seen against two bands (the wall above the table's back edge, the table below
#: it) has its outline on each moved onto one line (:func:`_shifted_to_one_line`) where each
#: holds this share of its fitted window's points at least.
MIN_BAND_PART = 0.1
#: ... and where the shift between them is this many standard errors at least.
MIN_SHIFT_T = 5.0
#: ... and of this many grains at least.
MIN_SHIFT_GRAINS = 0.25
#: ... and where each band's outline, fitted alone, has a slope as certain as this (deg)
#: and the slopes agree within this many of their joint standard errors.
MAX_PART_SE_DEG = 0.75
MAX_PART_Z = 1.5
#: ... and where one line through the outline so shifted scatters this much at most of one
#: line's through the outline as traced (rms).
MAX_SHIFTED_RMS = 0.8


def _shifted_to_one_line(fl: Flank, r: _Reading, o, limits) -> Flank:
    """The flank with its outline against each band shifted onto the line of the rest.

    A flank crossing the table's back edge is traced against the wall above it and the
    table below it, and its outline may lie a grain apart on the two: its rim grains
    stand out against one and not the other (a shaded flank against wood). One straight
    line through both then turns towards the shift, up to a degree. The offsets of
    parallel lines, one per band (:func:`reposekit.imaging.fit.part_offsets`), are
    taken off each band's points (``shift``); the flank's standard error is then at
    least that of the common slope and that of one line through the outline as traced
    (:func:`_fit_flank`). Unchanged where the reading found no band boundaries, where fewer
    than two bands hold :data:`MIN_BAND_PART` of the window's points each, where no band's
    shift is :data:`MIN_SHIFT_T` standard errors and :data:`MIN_SHIFT_GRAINS` from the
    others', where the bands' outlines fitted alone are not straight lines of one slope
    (:data:`MAX_PART_SE_DEG`, :data:`MAX_PART_Z`), or where the outline shifted is not
    closer to one line than as traced (:data:`MAX_SHIFTED_RMS`)."""
    edges = r.scene.get("edges") if r.scene else None
    if not edges:
        return fl
    xi, yi = r.base.to_image(fl.u, fl.v)
    band = np.sum([np.asarray(yi) > e.y_at(xi) for e in edges], axis=0)
    sel = fl.window(*_window(fl, r.fit_range, o, limits))
    parts, counts = np.unique(band[sel], return_counts=True)
    big = parts[counts >= max(MIN_BAND_PART * sel.sum(), 10)]
    if big.size < 2:
        return fl
    use = sel & np.isin(band, big)
    code = np.searchsorted(big, band[use])
    u, v = fl.u[use], fl.v[use]
    offsets, offsets_se, se_deg = part_offsets(u, v, code)
    shift_px = float(np.max(np.abs(offsets)))
    if (shift_px < MIN_SHIFT_GRAINS * (r.grain_px or 0.0)
            or not np.any(np.abs(offsets) > MIN_SHIFT_T * offsets_se)):
        return fl  # (no shift told from the outline's grain-scale wiggle)
    # Each band's outline a straight line of the same slope, told within the band alone:
    # otherwise the shift is the outline bending (a shoulder, a drift towards the back
    # edge), which one intercept per band would take for a shift.
    own = [robust_line(u[code == j], v[code == j]) for j in range(big.size)]
    angles = np.array([f.angle_deg for f in own])
    ses = np.array([f.se_deg for f in own])
    if ses.max() > MAX_PART_SE_DEG or np.ptp(angles) > MAX_PART_Z * np.hypot(*np.sort(ses)[-2:]):
        return fl
    # (relative to the band holding most of the window: the drawn line stays on it)
    ref = int(np.argmax([np.sum(code == j) for j in range(big.size)]))
    shift = np.zeros(fl.u.size)
    for j, b in enumerate(big):
        shift[band == b] = offsets[j] - offsets[ref]
    # A shift that is there explains the outline: one line through it shifted lies closer
    # (0.4-0.7 of the scatter on independent scenes 54, 67, 98, 111). A dent of the outline
    # beside the back edge taken for one does not (bench 20146: 1.17, and 1.9 deg off).
    traced, shifted = robust_line(fl.u[sel], fl.v[sel]), robust_line(fl.u[sel], (fl.v - shift)[sel])
    if shifted.rms_px > MAX_SHIFTED_RMS * traced.rms_px:
        return fl
    # (its window stays where the outline as traced sets it: ``vs`` unshifted)
    return replace(fl, v=fl.v - shift, shift=shift, shift_se_deg=se_deg)


def _fit_flank(fl: Flank, fit_range, o, limits, height, px, to_img, grain_px=None):
    """The line of one flank: ``(result or None, reason refused or None, warnings,
    the flank's points left out of the fit as stretches off its line, or None)``."""
    warnings = []
    lo, hi = _window(fl, fit_range, o, limits)
    sel = fl.window(lo, hi)
    if sel.sum() < 3:
        return None, (f"the {fl.side} flank has only {int(sel.sum())} contour points between "
                      f"{lo:.0%} and {hi:.0%} of its height"), warnings, None

    def line(v):
        if grain_px:
            # A stretch traced on something else (a shadow's rim, a band edge) is left out.
            return line_clear_of_excursions(fl.u[sel], v[sel], 1.5 * grain_px,
                                            int(round(2 * grain_px)))
        return robust_line(fl.u[sel], v[sel])

    fit = line(fl.v)
    if fl.shift is not None:
        # Shifted onto one line across bands: its slope no surer than read within them,
        # nor than the outline as traced (a shift must not make an outline scattered by
        # the heap's likeness to the table look certain).
        fit.se_deg = max(fit.se_deg, fl.shift_se_deg, line(fl.v + fl.shift).se_deg)
    reason, w = check_flank(fl.side, fit, fl.span, limits)
    warnings += w
    if reason:
        return None, reason, warnings, None
    expected = 1 if fl.side == "left" else -1
    if np.sign(fit.slope) != expected:
        return None, (f"the {fl.side} flank does not fall away from the apex (fitted slope "
                      "goes the wrong way): no heap shape found"), warnings, None
    left_out_px = []
    excluded = np.zeros(fl.u.size, bool)  # (of the flank's points: the stretches left out)
    if fit.left_out is not None:
        excluded[np.flatnonzero(sel)[fit.left_out]] = True
        u_w, v_w = fl.u[sel], fl.v[sel]
        # Contiguous stretches of points left out, each drawn as a polyline.
        edges = np.flatnonzero(np.diff(np.r_[0, fit.left_out.astype(np.int8), 0]))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            xi, yi = to_img(u_w[a:b], v_w[a:b])
            left_out_px.append(np.column_stack([xi, yi]).round(1).tolist())
        share = float(fit.left_out.mean())
        if share > limits["warn_left_out"]:
            warnings.append(f"{share:.0%} of the {fl.side} flank's fitted outline was left out: "
                            "stretches departing from its line by more than 1.5 grains "
                            "(traced on a shadow's rim, a band edge, or a patch of the "
                            "table's colour)")
    halves = fl.window(lo, 0.5 * (lo + hi))[sel]
    fitted = tuple(float(fit.inlier[h].mean()) if h.any() else 0.0 for h in (halves, ~halves))
    curv = _bend(fl, *limits["bend_range"], excluded)
    curved = bool(abs(curv["delta_deg"]) > limits["curved_deg"]
                  and abs(curv["t"]) > limits["curved_t"])
    segments = _segments(fl)
    # The fitted line drawn from the toe level to the apex height.
    v_ends = np.array([fl.bed_v, fl.apex_v])
    u_ends = (v_ends - fit.intercept) / fit.slope
    xi, yi = to_img(u_ends, v_ends)
    toe_x, toe_y = to_img(fl.toe_u, fl.bed_v)
    band_shift = 0.0 if fl.shift is None else -float(fl.shift[np.argmax(np.abs(fl.shift))])
    res = FlankResult(
        side=fl.side, deg=abs(fit.angle_deg),
        se_deg=float(np.hypot(fit.se_deg, outline_floor_deg(height))), fit_se_deg=fit.se_deg,
        rms_px=fit.rms_px * px,
        r2=fit.r2, n_points=fit.n, n_eff=fit.n_eff, fit_range=(lo, hi),
        line_px=((float(xi[0]), float(yi[0])), (float(xi[1]), float(yi[1]))),
        curvature_deg=curv["delta_deg"], curvature_t=curv["t"], curved=curved,
        segments=segments, toe_px=(float(toe_x), float(toe_y)), bed_height_px=fl.bed_v * px,
        left_out_px=left_out_px, fitted_share=fitted, band_shift_px=band_shift * px)
    return res, None, warnings, excluded


def _bend(fl: Flank, lo: float, hi: float, excluded: np.ndarray | None = None) -> dict:
    """Curvature check: upper-half minus lower-half angle of the flank between ``lo``, ``hi``.

    Positive: steeper towards the apex (concave, as a slope that ran out onto a bed);
    negative: flatter towards the apex (convex, a rounded heap). ``t`` is the
    difference over its standard error (autocorrelation-corrected fits). Points
    ``excluded`` (stretches the flank's fit left out) are left out here too.
    """
    mid = 0.5 * (lo + hi)
    parts = []
    for a, b in ((lo, mid), (mid, hi)):
        sel = fl.window(a, b) if excluded is None else fl.window(a, b) & ~excluded
        if sel.sum() < 8:
            return {"delta_deg": float("nan"), "t": float("nan")}
        parts.append(robust_line(fl.u[sel], fl.v[sel]))
    delta = abs(parts[1].angle_deg) - abs(parts[0].angle_deg)
    se = float(np.hypot(parts[0].se_deg, parts[1].se_deg))
    return {"delta_deg": float(delta), "t": float(delta / se) if se > 0 else float("inf")}


def _segments(fl: Flank) -> list[Segment]:
    """Toe, middle and top thirds of a flank (by height from its toe to the apex).

    The toe angle is the mean inclination from the toe to one third of the height
    (the line a person draws from the foot of the slope: a fit there is dragged flat
    by the run-out onto the bed); the middle and top angles are robust fits of
    their thirds, the top ending at the shoulder where the flank meets the apex.
    """
    out = []
    i1 = fl.level_index(1 / 3)
    du = abs(fl.u[i1] - fl.toe_u)
    if du > 0 and i1 < fl.toe_index:
        out.append(Segment(fl.side, "toe", float(np.degrees(np.arctan(fl.span / 3 / du))),
                           "chord"))
    for part, (lo, hi) in (("middle", (1 / 3, 2 / 3)), ("top", (2 / 3, 1.0))):
        sel = fl.window(lo, hi)
        if sel.sum() >= 5:
            fit = robust_line(fl.u[sel], fl.v[sel])
            out.append(Segment(fl.side, part, abs(fit.angle_deg), "fit"))
    return out
