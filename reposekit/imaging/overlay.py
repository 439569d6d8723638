"""Draw a measurement on its image: contour, base line, fitted lines, angles."""

from __future__ import annotations

import os

import cv2
import numpy as np

from reposekit.io import atomic_write_bytes

from .measurement import Measurement

__all__ = ["draw_overlay", "write_overlay"]

_GREEN, _BLUE, _RED, _YELLOW, _WHITE = (60, 200, 60), (255, 120, 0), (0, 0, 255), (0, 220, 255), \
    (255, 255, 255)
_DARK, _LIGHT_RED = (30, 30, 30), (90, 90, 255)  # label boxes; an error on a dark box
_CYAN, _MAGENTA = (230, 210, 40), (220, 60, 220)  # scene classes: level edges, cast shadow
_ORANGE = (0, 140, 255)  # outline left out of a flank's fit


def draw_overlay(image: np.ndarray, m: Measurement) -> np.ndarray:
    """A BGR copy of ``image`` with the measurement drawn on it.

    ``image`` is the picture in the measured frame (after ROI crop and perspective
    correction it is the full input again: coordinates are in input pixels); a
    smaller copy (decoded at reduced size) is handled by scaling.
    """
    img = image if image.ndim == 3 else cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    img = np.ascontiguousarray(img).copy()
    h, w = img.shape[:2]
    k = 1.0
    if m.image_size and m.image_size[0] > 0:
        k = w / m.image_size[0]
    thick = max(1, int(round(max(h, w) / 600)))
    font = max(0.4, max(h, w) / 1500)

    def P(pt):
        return (int(round(pt[0] * k)), int(round(pt[1] * k)))

    extra = _draw_scene(img, m, P, thick, font)
    if m.profile_px:
        pts = (np.asarray(m.profile_px) * k).round().astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [pts], False, _GREEN, thick, cv2.LINE_AA)
    if m.base.get("points_px"):
        a, b = m.base["points_px"]
        cv2.line(img, P(a), P(b), _BLUE, thick, cv2.LINE_AA)
    for f in m.flanks.values():
        for run in f.left_out_px:
            pts = (np.asarray(run) * k).round().astype(np.int32).reshape(-1, 1, 2)
            cv2.polylines(img, [pts], False, _ORANGE, thick + 1, cv2.LINE_AA)
    if any(f.left_out_px for f in m.flanks.values()):
        extra += (("outline left out of the fit", "line", _ORANGE),)
    for side, f in m.flanks.items():
        a, b = f.line_px
        cv2.line(img, P(a), P(b), _RED, thick + 1, cv2.LINE_AA)
        label = f"{side} {f.deg:.1f} deg"
        if f.curved:
            label += " (curved)"
        mid = P(((a[0] + b[0]) / 2, (a[1] + b[1]) / 2))
        off = int(-40 * font) if side == "left" else int(10 * font)
        org = (max(0, min(w - 10, mid[0] + (int(-180 * font) if side == "left" else off))),
               max(15, mid[1] - int(15 * font)))
        _label(img, label, org, _YELLOW, font, thick)
        if f.toe_px:
            cv2.circle(img, P(f.toe_px), thick * 3, _YELLOW, -1, cv2.LINE_AA)
    if m.apex_px:
        cv2.drawMarker(img, P(m.apex_px), _YELLOW, cv2.MARKER_CROSS, int(20 * font), thick)
    head = (f"mean {m.mean_deg:.1f} deg" if m.ok and m.mean_deg is not None
            else f"NOT MEASURED: {m.error}")
    for side in m.refused_flanks if m.ok else ():
        head += f" ({m.mode} flank alone; the {side} one refused)"
    y = int(30 * font) + 5
    for line in _wrap(head, max(20, int(w / (18 * font)))):
        _label(img, line, (10, y), _WHITE if m.ok else _LIGHT_RED, font, thick)
        y += int(36 * font)
    _legend(img, font, thick, extra)
    if m.path:  # which image this is, once the overlay lies in a folder of many
        name = os.path.basename(m.path)
        (tw, _), _ = cv2.getTextSize(name, cv2.FONT_HERSHEY_SIMPLEX, 0.8 * font, thick)
        _label(img, name, (max(0, w - tw - 12), h - int(12 * font)), _WHITE, 0.8 * font,
               thick)
    return img


def _label(img, text, org, color, font, thick):
    """Text on a dark box: readable on a light render background as on a dark photo."""
    face = cv2.FONT_HERSHEY_SIMPLEX
    (tw, th), base = cv2.getTextSize(text, face, font, thick)
    x, y = org
    pad = max(2, int(4 * font))
    x0, y0 = max(0, x - pad), max(0, y - th - pad)
    x1, y1 = min(img.shape[1], x + tw + pad), min(img.shape[0], y + base + pad)
    box = img[y0:y1, x0:x1]
    box[:] = (0.25 * box + 0.75 * np.array(_DARK)).astype(img.dtype)
    cv2.putText(img, text, (x, y), face, font, color, thick, cv2.LINE_AA)


#: What each mark of an overlay means (drawn in its lower left corner).
LEGEND = (("contour", "line", _GREEN), ("base line", "line", _BLUE),
          ("fitted flank", "line", _RED), ("toe", "dot", _YELLOW), ("apex", "cross", _YELLOW))


def _draw_scene(img, m, P, thick, font) -> tuple:
    """The classes of a scene: level edges (labelled by what they bound) and the cast
    shadow that was cut away (outlined and shaded). Returns their legend entries."""
    extra = []
    # (thin lines across a band, the grout of a tiled wall, bound no class)
    edges = [e for e in m.base.get("level_edges") or [] if not e.get("line")]
    for e in edges:
        a, b = e["points_px"]
        cv2.line(img, P(a), P(b), _CYAN, max(1, thick - 1), cv2.LINE_AA)
        if e.get("label"):
            y = int(round((P(a)[1] + P(b)[1]) / 2))
            _label(img, e["label"], (int(img.shape[1] * 0.62), max(15, y - 4)), _CYAN,
                   0.6 * font, max(1, thick - 1))
    if edges:
        extra.append(("level edge (class boundary)", "line", _CYAN))
    shadows = (m.scene or {}).get("shadow_px") or []
    if shadows:
        polys = [np.array([P(p) for p in poly], np.int32).reshape(-1, 1, 2) for poly in shadows]
        tint = img.copy()
        cv2.fillPoly(tint, polys, _MAGENTA)
        img[:] = (0.6 * img + 0.4 * tint).astype(img.dtype)
        cv2.polylines(img, polys, True, _MAGENTA, thick, cv2.LINE_AA)
        extra.append(("cast shadow (cut away)", "line", _MAGENTA))
    if m.base.get("method") == "toes on level edges" and m.base.get("points_px"):
        a, b = m.base["points_px"]
        _label(img, "support line (toes)", (P(b)[0] + 8, P(b)[1] + 4), _BLUE, 0.6 * font,
               max(1, thick - 1))
    return tuple(extra)


def _legend(img, font, thick, extra=()):
    h = img.shape[0]
    f = 0.7 * font
    step = int(28 * f) + 6
    entries = LEGEND + tuple(extra)
    x, y = 12, h - 12 - step * (len(entries) - 1)
    for text, mark, color in entries:
        _label(img, " " * 8 + text, (x, y), _WHITE, f, thick)
        cy, seg = y - int(8 * f), int(30 * f)
        if mark == "line":
            cv2.line(img, (x + 2, cy), (x + 2 + seg, cy), color, thick + 1, cv2.LINE_AA)
        elif mark == "dot":
            cv2.circle(img, (x + 2 + seg // 2, cy), thick * 3, color, -1, cv2.LINE_AA)
        else:
            cv2.drawMarker(img, (x + 2 + seg // 2, cy), color, cv2.MARKER_CROSS, seg, thick)
        y += step


def _wrap(text: str, width: int) -> list[str]:
    words, lines, cur = text.split(), [], ""
    for wd in words:
        if len(cur) + len(wd) + 1 > width and cur:
            lines.append(cur)
            cur = wd
        else:
            cur = f"{cur} {wd}".strip()
    return lines + ([cur] if cur else [])


def write_overlay(image: np.ndarray | None, m: Measurement, folder: str | os.PathLike,
                  name: str | None = None) -> str | None:
    """Write the overlay of ``m`` into ``folder`` (PNG, or JPEG for large images).

    Returns the file written, or None when there is no image to draw on.
    """
    if image is None:
        return None
    out = draw_overlay(image, m)
    stem = name or (os.path.splitext(os.path.basename(m.path))[0] if m.path else "array")
    big = out.shape[0] * out.shape[1] > 4_000_000
    ext = ".jpg" if big else ".png"
    ok, buf = cv2.imencode(ext, out, [cv2.IMWRITE_JPEG_QUALITY, 90] if big else [])
    if not ok:  # pragma: no cover - encoder failure
        return None
    path = os.path.join(os.fspath(folder), f"{stem}_overlay{ext}")
    atomic_write_bytes(path, buf.tobytes())
    return path
