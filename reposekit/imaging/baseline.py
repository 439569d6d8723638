"""Step 4: the base line, the supporting surface under the heap.

Angles of repose are measured against the table or plate the heap stands on, not
against the image rows, so a camera rolled by a few degrees does not bias them.
Two situations are told apart from the heap region itself:

* ``"bottom"``: the table is on the background side of the threshold, so the heap
  region ends at the table and its lower edge *is* the base;
* ``"ground"``: the table (or floor) falls on the heap side of the threshold and
  the region reaches the bottom of the image; the base is then the flat top edge
  of that band on either side of the heap.

Either way the line is found by RANSAC and refined with a Tukey fit, so grains
rolled away from the heap or a ragged toe do not tilt it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contour import lower_profile, upper_profile
from .fit import ransac_line, robust_line

__all__ = ["BaseLine", "detect_base", "BaseError"]


class BaseError(ValueError):
    """The supporting surface could not be found or is implausible."""


@dataclass
class BaseLine:
    """A straight base line in image coordinates (x right, y down).

    The base frame has ``u`` along the line (to the right) and ``v`` the height
    above it (up, perpendicular to the line).

    Attributes
    ----------
    x0, y0 : float
        A point on the line.
    roll_deg : float
        Angle of the line to the image rows; positive when it descends to the right
        on screen (the camera was rolled anticlockwise).
    method : str
        ``"bottom"``, ``"ground"`` or ``"given"``.
    rms_px : float
        Scatter of the points the line was fitted to.
    n : int
        Points used.
    """

    x0: float
    y0: float
    roll_deg: float
    method: str = "given"
    rms_px: float = 0.0
    n: int = 0

    @property
    def direction(self) -> np.ndarray:
        r = np.radians(self.roll_deg)
        return np.array([np.cos(r), np.sin(r)])

    @property
    def normal_up(self) -> np.ndarray:
        r = np.radians(self.roll_deg)
        return np.array([np.sin(r), -np.cos(r)])

    def to_base(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Image ``(x, y)`` to base-frame ``(u, v)``."""
        dx, dy = np.asarray(x, float) - self.x0, np.asarray(y, float) - self.y0
        d, n = self.direction, self.normal_up
        return dx * d[0] + dy * d[1], dx * n[0] + dy * n[1]

    def to_image(self, u, v) -> tuple[np.ndarray, np.ndarray]:
        """Base-frame ``(u, v)`` to image ``(x, y)``."""
        u, v = np.asarray(u, float), np.asarray(v, float)
        d, n = self.direction, self.normal_up
        return self.x0 + u * d[0] + v * n[0], self.y0 + u * d[1] + v * n[1]

    def y_at(self, x) -> np.ndarray:
        """Image row of the line at column ``x``."""
        return self.y0 + (np.asarray(x, float) - self.x0) * np.tan(np.radians(self.roll_deg))

    def scaled(self, factor: float) -> BaseLine:
        """The same line in an image resized by ``factor``."""
        return BaseLine(self.x0 * factor, self.y0 * factor, self.roll_deg, self.method,
                        self.rms_px * factor, self.n)


def _fit(x, y, tol: float, method: str, seed: int = 0) -> BaseLine:
    a, b, inl = ransac_line(x, y, tol, seed=seed)
    fit = robust_line(x[inl], y[inl], init=(a, b))
    xm = float(np.mean(x[inl]))
    return BaseLine(xm, float(fit.predict(xm)), float(np.degrees(np.arctan(fit.slope))),
                    method, fit.rms_px, int(inl.sum()))


def _ground(region: np.ndarray, tol: float, max_roll_deg: float, seed: int = 0
            ) -> tuple[BaseLine, float]:
    h, w = region.shape
    xu, yu = upper_profile(region)
    apex_x = float(np.median(xu[yu <= yu.min() + 2]))
    left, right = xu < apex_x, xu > apex_x
    if left.sum() >= 5 and right.sum() >= 5:
        # RANSAC over near-horizontal lines through one point on each side of the apex:
        # the table top is the line most profile points lie on (a flank is too steep to
        # qualify, and a long baseline fixes the roll).
        rng = np.random.default_rng(seed)
        il = rng.choice(np.flatnonzero(left), 400)
        ir = rng.choice(np.flatnonzero(right), 400)
        slope = (yu[ir] - yu[il]) / (xu[ir] - xu[il])
        ok = np.abs(slope) < np.tan(np.radians(max_roll_deg))
        if ok.any():
            il, ir, slope = il[ok], ir[ok], slope[ok]
            icpt = yu[il] - slope * xu[il]
            res = yu[None, :] - (icpt[:, None] + slope[:, None] * xu[None, :])
            inl = np.abs(res) < tol
            under = res > tol                 # (rows grow downward)
            # Each side must hold part of the line (a bed on one side only does not), and
            # the heap and what lies beside it stand on the line: each side's points below
            # it count against it. (Loose grains in a row beside a toe make a second flat
            # edge a grain above the table's: a line resting on them and on the table at the
            # other side holds as many points, with the table beside the toe below it.)
            score = np.minimum((inl & left).sum(axis=1) - (under & left).sum(axis=1),
                               (inl & right).sum(axis=1) - (under & right).sum(axis=1))
            # ... and hardly any profile point lies below it (this rejects lines through
            # the rounded apex).
            score = np.where(under.mean(axis=1) < 0.05, score, 0)
            k = int(np.argmax(score))
            on = inl[k]
            if score[k] >= max(5, 0.02 * xu.size):
                fit = robust_line(xu[on], yu[on], init=(icpt[k], slope[k]))
                xm = float(xu[on].mean())
                base = BaseLine(xm, float(fit.predict(xm)),
                                float(np.degrees(np.arctan(fit.slope))), "ground",
                                fit.rms_px, int(on.sum()))
                return base, max(on.mean(), 0.1)
    # The region runs off the image bottom and shows no flat band on both sides: the
    # surface it stands on is hidden or is part of the deposit. Take the image rows.
    return BaseLine(float(w / 2), float(h - 1), 0.0, "image-bottom", 0.0, 0), 1.0


def detect_base(region: np.ndarray, *, method: str = "auto", max_roll_deg: float = 10.0
                ) -> BaseLine:
    """Find the supporting surface under a heap region.

    Parameters
    ----------
    region : ndarray of bool
        The heap region (see :func:`reposekit.imaging.contour.select_heap`).
    method : {"auto", "bottom", "ground"}
        See the module notes; ``"auto"`` takes ``"ground"`` when the region runs
        along the bottom row of the image for more than half its width. When that
        band is not flat on both sides of the heap, the bottom image row is taken
        (``method == "image-bottom"``: angles against the image rows).
    max_roll_deg : float
        Lines steeper than this are rejected as implausible.

    Returns
    -------
    BaseLine

    Raises
    ------
    BaseError
        No straight supporting edge, or one tilted beyond ``max_roll_deg``.
    """
    h, w = region.shape
    xl, yl = lower_profile(region)
    if xl.size < 10:
        raise BaseError("the heap region is too narrow to find its base")
    at_bottom = yl >= h - 1
    if method == "auto":
        method = "ground" if at_bottom.mean() > 0.5 else "bottom"
    tol = max(2.0, 4e-3 * np.hypot(h, w))
    if method == "bottom":
        keep = ~at_bottom
        # The toes are thin and ragged: use the middle 80 % of the region's columns.
        lo, hi = np.percentile(xl, [10, 90])
        keep &= (xl >= lo) & (xl <= hi)
        if keep.sum() < 10:
            raise BaseError("the heap's lower edge is not visible (it runs off the image bottom)")
        base = _fit(xl[keep], yl[keep], tol, "bottom")
        support = keep.sum() / max(xl.size, 1)
    elif method == "ground":
        base, support = _ground(region, tol, max_roll_deg)
    else:
        raise ValueError(f"base method must be 'auto', 'bottom' or 'ground', not {method!r}")
    if abs(base.roll_deg) > max_roll_deg:
        raise BaseError(f"the base line found is tilted {base.roll_deg:+.1f} deg to the image "
                        f"rows (limit {max_roll_deg:g} deg): it is probably not the table edge")
    if support < 0.1:
        raise BaseError("too few points lie on a straight base line")
    return base
