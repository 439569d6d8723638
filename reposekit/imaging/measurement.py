"""Step 7: the result of measuring one image.

:class:`Measurement` is a plain record, in the spirit of a statsmodels results
object: every number the pipeline found, the reason when it failed, a
:meth:`~Measurement.to_dict` that is JSON-able and a :meth:`~Measurement.summary`
to read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from reposekit.io import to_jsonable

__all__ = ["Measurement", "FlankResult", "Segment"]

PARTS = ("toe", "middle", "top")


@dataclass
class Segment:
    """Angle of one third of a flank (by height): ``part`` is toe, middle or top."""

    flank: str
    part: str
    deg: float
    method: str = "fit"

    def to_dict(self) -> dict:
        return {"flank": self.flank, "part": self.part, "deg": self.deg, "method": self.method}


@dataclass
class FlankResult:
    """The straight-line fit of one flank (see :class:`Measurement`)."""

    side: str
    deg: float
    #: Standard error of ``deg``: the line fit's (``fit_se_deg``), the outline's floor
    #: (:func:`pipeline.outline_floor_deg` of the heap's height) and, on a bench scene, the
    #: faint outline's (:func:`pipeline.contrast_floor_deg` of ``edge_step``) in quadrature.
    se_deg: float
    rms_px: float
    r2: float
    n_points: int
    n_eff: float
    fit_range: tuple[float, float]
    line_px: tuple[tuple[float, float], tuple[float, float]]
    curvature_deg: float = math.nan
    curvature_t: float = math.nan
    curved: bool = False
    segments: list[Segment] = field(default_factory=list)
    toe_px: tuple[float, float] | None = None
    bed_height_px: float = 0.0
    #: Stretches of outline left out of the fit (polylines, image pixels): they departed
    #: from the line, traced on something else (a shadow's rim, a band edge).
    left_out_px: list = field(default_factory=list)
    #: Share of the points in the lower and upper half of the fit window (by height) that
    #: the line rests on (not left out, not the biweight's outliers).
    fitted_share: tuple[float, float] | None = None
    #: Standard error of the line fit alone (its residuals' scatter, corrected for their
    #: correlation along the outline): what the quality gates on a flank's scatter read.
    fit_se_deg: float | None = None
    #: How far the outline steps up from the table and wall, in their noise (the median over
    #: the fitted window; bench scenes only): a few units only, the heap barely stands out.
    edge_step: float | None = None
    #: Where the flank crosses the table's back edge and its outline lay apart against the
    #: wall and the table, the shift taken off one of them to fit one line (image pixels,
    #: signed: positive moved up); 0 where none was.
    band_shift_px: float = 0.0

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["segments"] = [s.to_dict() for s in self.segments]
        return d


@dataclass
class Measurement:
    """Angle of repose measured on one image.

    Attributes
    ----------
    path : str or None
        Source file (None for an array).
    ok : bool
        False when the image could not be measured or failed the quality gate;
        ``error`` then says why and no angle is reported.
    error : str or None
    warnings : list of str
        Things a person should know (curved flank, heap near the border, ...).
    left_deg, right_deg : float or None
        Angle of each flank against the base line; None for a flank that is not
        there (a wall side) or not measured.
    mean_deg : float or None
        Mean of the flanks measured.
    left_se_deg, right_se_deg, mean_se_deg : float or None
        Standard errors: each flank's line fit's and the floor of its outline
        (:func:`pipeline.outline_floor_deg`: 0.15 deg on a heap 100 working pixels high,
        0.06 on one 400 high) in quadrature; the mean's from both.
    mode : str or None
        ``"both"``, ``"left"`` or ``"right"`` (the flanks measured).
    height_px, width_px : float or None
        Heap height above the base and its width along the base (toe to toe, or
        toe to wall), in pixels of the input image.
    apex_px : (x, y) or None
        Apex in image pixels.
    scale_mm_per_px : float or None
        The scale given; then ``height_mm`` and ``width_mm`` are set.
    roll_deg : float or None
        Tilt of the base line to the image rows. It is the camera's roll only when
        ``base["roll_source"]`` is ``"level edges"`` (table edges spanning the
        picture); ``base["roll_is"]`` says what it is otherwise.
    base : dict
        The base line: end points, roll, how it was found (``method``), where its
        direction came from (``roll_source``, ``roll_is``) and the level edges seen.
    scene : dict
        When the picture was read as a bench scene: the class names, the cast
        shadow cut away (``shadow_px`` outlines, ``shadow_side``) and the share of
        the picture in each class.
    flanks : dict
        ``{"left": FlankResult, "right": FlankResult}`` for the flanks measured.
    refused_flanks : dict
        ``{side: reason}`` for a flank of a heap standing on a table that was found
        but could not be traced (``flanks="auto"``): the angle is then the other
        flank's alone, ``mode`` names that one, and a warning says so.
    segments : list of Segment
        Toe, middle and top angles of each flank.
    profile_px : list of (x, y)
        The upper contour in image pixels.
    image_size : (width, height)
    options : dict
        The options the measurement ran with.
    """

    path: str | None = None
    ok: bool = False
    error: str | None = None
    warnings: list[str] = field(default_factory=list)
    left_deg: float | None = None
    right_deg: float | None = None
    mean_deg: float | None = None
    left_se_deg: float | None = None
    right_se_deg: float | None = None
    mean_se_deg: float | None = None
    mode: str | None = None
    height_px: float | None = None
    width_px: float | None = None
    apex_px: tuple[float, float] | None = None
    height_mm: float | None = None
    width_mm: float | None = None
    scale_mm_per_px: float | None = None
    roll_deg: float | None = None
    base: dict = field(default_factory=dict)
    flanks: dict = field(default_factory=dict)
    segments: list[Segment] = field(default_factory=list)
    profile_px: list = field(default_factory=list, repr=False)
    image_size: tuple[int, int] | None = None
    options: dict = field(default_factory=dict, repr=False)
    binarization: dict = field(default_factory=dict, repr=False)
    scene: dict = field(default_factory=dict, repr=False)
    refused_flanks: dict = field(default_factory=dict)

    # -- convenience ---------------------------------------------------------------------
    def flank(self, side: str) -> FlankResult | None:
        return self.flanks.get(side)

    def segment(self, flank: str, part: str) -> float | None:
        """Angle of one third of a flank, e.g. ``m.segment("left", "toe")``."""
        for s in self.segments:
            if s.flank == flank and s.part == part:
                return s.deg
        return None

    @property
    def curved(self) -> bool:
        """True when any measured flank is significantly curved."""
        return any(f.curved for f in self.flanks.values())

    def to_dict(self, profile: bool = False) -> dict[str, Any]:
        """JSON-able dict (NaN becomes None). ``profile=True`` adds the contour points."""
        d = {
            "path": self.path, "ok": self.ok, "error": self.error,
            "warnings": list(self.warnings),
            "left_deg": self.left_deg, "right_deg": self.right_deg, "mean_deg": self.mean_deg,
            "left_se_deg": self.left_se_deg, "right_se_deg": self.right_se_deg,
            "mean_se_deg": self.mean_se_deg, "mode": self.mode,
            "left_rms_px": _get(self.flanks.get("left"), "rms_px"),
            "right_rms_px": _get(self.flanks.get("right"), "rms_px"),
            "left_r2": _get(self.flanks.get("left"), "r2"),
            "right_r2": _get(self.flanks.get("right"), "r2"),
            "curved": self.curved if self.ok else None,
            "height_px": self.height_px, "width_px": self.width_px, "apex_px": self.apex_px,
            "height_mm": self.height_mm, "width_mm": self.width_mm,
            "scale_mm_per_px": self.scale_mm_per_px, "roll_deg": self.roll_deg,
            "base": self.base,
            "segments": [s.to_dict() for s in self.segments],
            "flanks": {k: v.to_dict() for k, v in self.flanks.items()},
            "image_size": self.image_size,
            "binarization": self.binarization,
            "scene": self.scene,
            "refused_flanks": dict(self.refused_flanks),
        }
        if profile:
            d["profile_px"] = self.profile_px
        return to_jsonable(d)

    def row(self) -> dict[str, Any]:
        """One flat table row (what :func:`measure_folder` and ``--csv`` write)."""
        r = {"path": self.path, "ok": self.ok, "left_deg": self.left_deg,
             "right_deg": self.right_deg, "mean_deg": self.mean_deg,
             "left_se_deg": self.left_se_deg, "right_se_deg": self.right_se_deg,
             "mode": self.mode, "height_px": self.height_px, "width_px": self.width_px,
             "height_mm": self.height_mm, "width_mm": self.width_mm,
             "roll_deg": self.roll_deg, "roll_source": self.base.get("roll_source"),
             "curved": self.curved if self.ok else None}
        for side in ("left", "right"):
            f = self.flanks.get(side)
            r[f"{side}_rms_px"] = _get(f, "rms_px")
            r[f"{side}_r2"] = _get(f, "r2")
            for part in PARTS:
                r[f"{side}_{part}_deg"] = self.segment(side, part)
        r["refused_flank"] = "; ".join(f"{k}: {v}" for k, v in self.refused_flanks.items()) or None
        r["error"] = self.error
        r["warnings"] = "; ".join(self.warnings)
        return to_jsonable(r)

    def summary(self) -> str:
        """A short report to read."""
        name = self.path or "<array>"
        lines = [f"Angle of repose: {name}", "=" * min(78, 17 + len(name))]
        if not self.ok:
            lines.append(f"NOT MEASURED: {self.error}")
        else:
            lines.append(f"flanks measured : {self.mode}")
            for side in ("left", "right"):
                f = self.flanks.get(side)
                if f is None:
                    continue
                lo, hi = f.fit_range
                lines.append(f"{side:>5} flank     : {f.deg:6.2f} deg +/- {f.se_deg:.2f}  "
                             f"(rms {f.rms_px:.2f} px, R2 {f.r2:.4f}, {f.n_points} points, "
                             f"heights {lo:.0%}-{hi:.0%})")
                segs = ", ".join(f"{s.part} {s.deg:.1f}" for s in f.segments)
                if segs:
                    lines.append(f"{'':>5} thirds     : {segs} deg"
                                 + ("  [curved]" if f.curved else ""))
            if self.mean_deg is not None:
                lines.append(f"mean            : {self.mean_deg:6.2f} deg +/- "
                             f"{self.mean_se_deg:.2f}")
            for side, reason in self.refused_flanks.items():
                lines.append(f"{side:>5} flank     : refused ({reason})")
            size = f"height {self.height_px:.1f} px, width {self.width_px:.1f} px"
            if self.height_mm is not None:
                size += f" ({self.height_mm:.1f} mm x {self.width_mm:.1f} mm)"
            lines.append(f"heap            : {size}")
            lines.append(f"base line       : roll {self.roll_deg:+.2f} deg "
                         f"({self.base.get('method')}; "
                         f"{self.base.get('roll_is', 'tilt to the image rows')})")
        for w in self.warnings:
            lines.append(f"warning: {w}")
        return "\n".join(lines)

    def __str__(self) -> str:  # pragma: no cover - convenience
        return self.summary()


def _get(obj, name):
    return None if obj is None else getattr(obj, name)
