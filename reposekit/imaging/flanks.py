"""Step 5: apex, left and right flanks, the toe, and the height window to fit.

Works in the base frame: ``u`` along the base line, ``v`` the height above it.

Two kinds of heap are recognised. A free cone (cylinder lifting) has two flanks
falling from the apex to the base. A single slope against a wall (pumping plate,
column collapse) has one flank; on the wall side the profile ends while still high,
and that side is not a flank. A profile that ends high *at the image border* is a
heap cut by the frame: that flank cannot be measured.

A deposit often runs out into a flat bed of grains before reaching the base
(column collapse, grains rolled away). The toe of the flank is where the profile
rises off that bed; heights of the fitting window are fractions of the flank
between its toe level and the apex.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import median_filter

__all__ = ["Flank", "FlankSplit", "FlankError", "EndsHighError", "find_flanks", "height_window",
           "smooth_profile", "departure_toe"]


class FlankError(ValueError):
    """The profile has no measurable flank."""


class EndsHighError(FlankError):
    """The profile ends high on both sides: neither side falls to the base."""


@dataclass
class Flank:
    """One flank of the heap in the base frame.

    Attributes
    ----------
    side : {"left", "right"}
    u, v : ndarray
        Profile points of this side, ordered from the apex outwards.
    vs : ndarray
        ``v`` smoothed over about a grain (for locating heights robustly).
    toe_index : int
        Index in ``u`` of the toe (where the flank meets the base or the bed).
    bed_v : float
        Level of the flat bed beyond the toe (0 when the flank reaches the base).
    apex_v : float
        Height of the apex.
    at_border : bool
        The profile of this side runs to the image border.
    toe_cut : bool
        The image border cuts the flank low down (below 15 % of its height).
    shift : ndarray or None
        Where the outline against each band behind it was shifted onto one line, each
        point's shift (taken off ``v``); None otherwise.
    shift_se_deg : float
        The standard error of the bands' common slope (deg) where shifted, 0 otherwise.
    """

    side: str
    u: np.ndarray = field(repr=False)
    v: np.ndarray = field(repr=False)
    vs: np.ndarray = field(repr=False)
    toe_index: int
    bed_v: float
    apex_v: float
    at_border: bool = False
    toe_cut: bool = False
    shift: np.ndarray | None = field(default=None, repr=False)
    shift_se_deg: float = 0.0

    @property
    def toe_u(self) -> float:
        return float(self.u[self.toe_index])

    @property
    def span(self) -> float:
        """Height of the flank from its toe level to the apex."""
        return float(self.apex_v - self.bed_v)

    def level_index(self, frac: float) -> int:
        """Index (from the apex outwards) where the smoothed flank first drops below a level.

        ``frac`` is the fraction of :attr:`span` above the toe level.
        """
        level = self.bed_v + frac * self.span
        below = np.flatnonzero(self.vs[: self.toe_index + 1] < level)
        return int(below[0]) if below.size else self.toe_index

    def window(self, lo: float, hi: float) -> np.ndarray:
        """Boolean selection of the points between heights ``lo`` and ``hi`` (fractions)."""
        # The top ends at the shoulder where the flank reaches the apex plateau.
        i_hi = self.level_index(min(hi, 0.98))
        i_lo = self.level_index(lo) if lo > 0.0 else self.toe_index
        sel = np.zeros(self.u.size, bool)
        sel[min(i_hi, i_lo): max(i_hi, i_lo) + 1] = True
        return sel


@dataclass
class FlankSplit:
    """Result of :func:`find_flanks`.

    Attributes
    ----------
    apex_u, apex_v : float
        Apex in the base frame (``apex_v`` is the heap height).
    left, right : Flank or None
        The flanks measured (None for a wall side or one not asked for).
    sides : dict
        What each side is: ``"flank"``, ``"wall"``, ``"border"`` (cut by the image
        frame) or ``"skipped"``.
    mode : {"both", "left", "right"}
    u_min, u_max : float
        Extent of the profile along the base.
    """

    apex_u: float
    apex_v: float
    left: Flank | None
    right: Flank | None
    sides: dict
    mode: str
    u_min: float
    u_max: float
    notes: list = field(default_factory=list)
    #: Height of a wall's top standing above the heap, the single flank rising to its
    #: face (None when the outline's top is the heap's).
    wall_top_v: float | None = None


def smooth_profile(v: np.ndarray, width: int) -> np.ndarray:
    """Running median of a profile over ``width`` samples (odd, at least 1)."""
    width = max(1, int(width) | 1)
    return median_filter(np.asarray(v, float), size=width, mode="nearest")


def _bed_level(d: np.ndarray, vs: np.ndarray, apex_v: float, outer: float = 0.8
               ) -> tuple[float, bool]:
    """Level and flatness of the outermost part of one side (distance ``d`` from the apex).

    ``outer``: the part beyond this fraction of the side's extent.
    """
    ext = d.max()
    outer = d >= outer * ext
    if outer.sum() < 5 or np.ptp(d[outer]) <= 0:
        return 0.0, False
    do, vo = d[outer], vs[outer]
    # Theil-Sen style slope (median of pairwise slopes on a subsample): a lone grain or
    # the pile against the far wall must not make a flat bed look sloped.
    idx = np.linspace(0, do.size - 1, min(do.size, 60)).astype(int)
    dd, vv = do[idx], vo[idx]
    i, j = np.triu_indices(dd.size, 1)
    ok = dd[j] != dd[i]
    slope = float(np.median((vv[j] - vv[i])[ok] / (dd[j] - dd[i])[ok])) if ok.any() else 0.0
    flat = abs(np.degrees(np.arctan(slope))) < 4.0
    return float(np.median(vo)), bool(flat)


def _wall_foot(d: np.ndarray, vs: np.ndarray, top: float) -> int:
    """Index where a near-vertical drop from the top ends, walking out (0: none).

    A drop of a tenth of the height within a run of 3 % of it is steeper than 73 deg: a
    wall's face, not a slope of grains (and more than a grain's bump). ``d`` is the
    distance from the top, increasing; ``vs`` the smoothed profile.
    """
    run, drop = 0.03 * top, 0.1 * top
    ahead = np.searchsorted(d, d + run)           # first sample a run further out
    ahead = np.minimum(ahead, d.size - 1)
    steep = (vs - vs[ahead]) >= drop
    first = np.flatnonzero(steep)
    # The face falls from the wall's top (within a tenth of it: its corner is rounded by
    # the outline's smoothing); a side that first falls as a slope has no wall's top.
    if first.size == 0 or vs[first[0]] < 0.9 * top or np.any(vs[:first[0]] < 0.8 * top):
        return 0
    # (follow the face down to where the profile stops falling steeply)
    j = int(first[0])
    while j < d.size - 1 and steep[j]:
        j += 1
    j = int(ahead[j - 1])
    return j if vs[j] >= 0.3 * top else 0   # (a wall falling to the table: not a foot)


def _run_between(d: np.ndarray, vs: np.ndarray, upper: float, lower: float) -> float:
    """Distance ``d`` run while the profile ``vs`` first falls from ``upper`` to ``lower``,
    each crossing interpolated between samples (to the profile's end where it never falls
    that low)."""
    def crossing(level):
        below = np.flatnonzero(vs < level)
        if below.size == 0:
            return float(d[-1])
        k = int(below[0])
        if k == 0:
            return float(d[0])
        t = (vs[k - 1] - level) / max(vs[k - 1] - vs[k], 1e-9)
        return float(d[k - 1] + t * (d[k] - d[k - 1]))

    return abs(crossing(lower) - crossing(upper))


def _side(side: str, u, v, vs, apex_u, apex_v, at_border, wall_top: bool = False
          ) -> tuple[Flank | None, str]:
    if side == "left":
        sel = u <= apex_u
        order = np.argsort(-u[sel])
    else:
        sel = u >= apex_u
        order = np.argsort(u[sel])
    us, vv, vss = u[sel][order], v[sel][order], vs[sel][order]
    if us.size < 3:
        return None, "wall"
    d = np.abs(us - apex_u)
    # With ``wall_top`` (this flank asked for by name, or the other side a wall) the top
    # may be the wall's, standing above the heap: this side then first drops down the
    # wall's face, and the flank begins at its foot, the heap's top against it.
    foot = _wall_foot(d, vss, apex_v) if wall_top else 0
    if foot:
        us, vv, vss, d = us[foot:], vv[foot:], vss[foot:], d[foot:]
        apex_v = float(vss[0])
    # A free flank falls below half the heap height; a side that never does ends at a
    # wall, or at the frame when it stops at the image border.
    half = np.flatnonzero(vss < 0.5 * apex_v)
    if half.size == 0:
        return None, ("border" if at_border else "wall")
    i_half = int(half[0])
    # A near-vertical drop is a wall's edge, not a flank: a slope at the angle of repose
    # (< 60 deg) needs a run of at least 0.17 H to fall from 0.5 H to 0.2 H. (The run
    # between where it crosses those heights: a wall's face falls within one image column,
    # and with the camera rolled that column's two samples lie apart along the base line,
    # by the fall times the roll's sine: 19 px for a 0.2 megapixel heap rolled 5 deg.)
    if _run_between(d, vss, 0.5 * apex_v, 0.2 * apex_v) < 0.08 * apex_v:
        return None, "wall"  # the drop is inside the picture, so it is not the frame
    # Beyond the flank something high again (the far wall of a channel, a frame merged
    # with the bed) is not part of it: stop the side there. Only a rise back over half the
    # height after the flank has fallen to a third counts: a rough flank wavers by a grain
    # about any level.
    deep = np.flatnonzero(vss[i_half:] < 0.35 * apex_v)
    k = i_half + int(deep[0]) if deep.size else vss.size
    rise = np.flatnonzero(vss[k:] > 0.5 * apex_v)
    end = k + int(rise[0]) if rise.size else us.size
    cut_by_far_wall = rise.size > 0
    us, vv, vss, d = us[:end], vv[:end], vss[:end], d[:end]
    bed_v, flat = _bed_level(d, vss, apex_v)
    end_v = float(np.median(vss[-max(3, vss.size // 50):]))
    toe_cut = False
    if at_border and not cut_by_far_wall and end_v > 0.05 * apex_v:
        # Still above the base where the picture ends: cut by the frame, unless the
        # profile has levelled out there (a bed of grains running off the picture). A
        # cut in the lowest 15 % (a grain or the very toe) leaves the flank measurable.
        end = d >= d.max() - max(0.3 * apex_v, 0.05 * d.max())
        _, flat_end = _bed_level(d[end], vss[end], apex_v, outer=0.0)
        if not flat_end:
            if end_v > 0.15 * apex_v:
                return None, "border"
            toe_cut = True
    if flat and bed_v > 0.05 * apex_v:
        # A flat bed of grains: walking out from the apex, the toe is the first point
        # within 5 % of the flank height of the bed (the bed is bumpy by about a grain).
        down = np.flatnonzero(vss <= bed_v + 0.05 * (apex_v - bed_v))
        toe = int(down[0]) if down.size else us.size - 1
    else:
        # The flank runs down to the base: the toe is where it first touches it (a table
        # band in the mask continues flat beyond that point).
        bed_v = 0.0
        down = np.flatnonzero(vss <= 0.02 * apex_v)
        toe = int(down[0]) if down.size else us.size - 1
    return Flank(side, us, vv, vss, toe, bed_v, apex_v, at_border, toe_cut), "flank"


def find_flanks(u: np.ndarray, v: np.ndarray, *, flanks: str = "auto",
                border_left: bool = False, border_right: bool = False,
                smooth: int | None = None) -> FlankSplit:
    """Locate the apex and the flanks of a heap profile.

    Parameters
    ----------
    u, v : ndarray
        Upper-profile points in the base frame, any order.
    flanks : {"auto", "both", "left", "right"}
        Which flanks to measure; ``"auto"`` takes both unless one side is a wall.
        ``"left"`` means the flank on the left of the apex (a heap against a wall
        on its right).
    border_left, border_right : bool
        Whether the profile reaches the left / right image border.
    smooth : int, optional
        Median window in samples; default 1.5 % of the profile length (odd, >= 5).

    Returns
    -------
    FlankSplit

    Raises
    ------
    FlankError
        No flank can be measured (both sides walls, heap cut by the frame, ...).
    """
    if flanks not in ("auto", "both", "left", "right"):
        raise ValueError(f"flanks must be 'auto', 'both', 'left' or 'right', not {flanks!r}")
    order = np.argsort(u)
    u, v = np.asarray(u, float)[order], np.asarray(v, float)[order]
    if u.size < 20:
        raise FlankError(f"only {u.size} contour points: the heap is too small")
    width = smooth or max(5, int(0.015 * u.size))
    vs = smooth_profile(v, width)
    vmax = float(vs.max())
    if vmax <= 0:
        raise FlankError("the heap has no height above its base line")
    # Apex: middle of the plateau within 2 % of the top (a rounded or flat top).
    top = np.flatnonzero(vs >= vmax - 0.02 * vmax)
    apex_u = float(np.median(u[top]))
    # One flank beside a wall (asked for by name, or the other side is one): the outline's
    # top may be the wall's (a box's), standing above the heap. (A peak with flanks on
    # both sides is the heap's own, however sharp.)
    left, l_kind = _side("left", u, v, vs, apex_u, vmax, border_left,
                         wall_top=flanks == "left")
    right, r_kind = _side("right", u, v, vs, apex_u, vmax, border_right,
                          wall_top=flanks == "right")
    if flanks == "auto" and l_kind == "flank" and r_kind == "wall":
        left, l_kind = _side("left", u, v, vs, apex_u, vmax, border_left, wall_top=True)
    elif flanks == "auto" and r_kind == "flank" and l_kind == "wall":
        right, r_kind = _side("right", u, v, vs, apex_u, vmax, border_right, wall_top=True)
    sides = {"left": l_kind, "right": r_kind}
    notes = []
    if flanks in ("left", "right"):
        other = "right" if flanks == "left" else "left"
        if sides[other] == "flank":
            sides[other] = "skipped"
        if flanks == "left":
            right = None
        else:
            left = None
        if sides[flanks] != "flank":
            raise FlankError(_why(flanks, sides[flanks]))
        mode = flanks
    else:
        bad = [s for s in ("left", "right") if sides[s] == "border"]
        if bad and flanks in ("auto", "both"):
            raise FlankError(_why(bad[0], "border"))
        if flanks == "both":
            for s in ("left", "right"):
                if sides[s] != "flank":
                    raise FlankError(_why(s, sides[s]) + " (asked for both flanks)")
            mode = "both"
        else:
            have = [s for s in ("left", "right") if sides[s] == "flank"]
            if not have:
                raise EndsHighError("no flank found: the profile ends high on both sides "
                                    "(walls or the image border)")
            mode = "both" if len(have) == 2 else have[0]
            if mode != "both":
                wall_side = "right" if mode == "left" else "left"
                notes.append(f"single slope against a wall on the {wall_side}")
    wall_top = None
    if mode != "both":
        # The heap's top is the measured flank's (below a wall's top standing above it).
        fl = left if mode == "left" else right
        if fl.apex_v < vmax:
            notes.append(f"the outline's top is a wall's standing above the heap: the {mode} "
                         f"flank rises to {fl.apex_v / vmax:.0%} of its height, against it")
            wall_top, apex_u, vmax = vmax, float(fl.u[0]), float(fl.apex_v)
    return FlankSplit(apex_u, vmax, left, right, sides, mode, float(u.min()), float(u.max()),
                      notes, wall_top)


def _why(side: str, kind: str) -> str:
    if kind == "border":
        other = "left" if side == "right" else "right"
        return (f"the heap is cut by the {side} image border: its {side} side runs out of "
                f"the picture while still high, so it cannot be measured (frame the whole "
                f"heap; if a wall stands at that border, measure the single slope with "
                f"flanks='{other}')")
    return f"there is no {side} flank: the {side} side ends at a wall"


def height_window(flank: Flank, lo: float, hi: float) -> np.ndarray:
    """Points of ``flank`` between heights ``lo`` and ``hi`` (fractions of its span)."""
    if not 0.0 <= lo < hi <= 1.0:
        raise ValueError(f"fit range must satisfy 0 <= lo < hi <= 1, got ({lo}, {hi})")
    return flank.window(lo, hi)


def departure_toe(flank: Flank, slope: float, steeper_deg: float = 12.0,
                  smooth: int = 5) -> Flank:
    """The flank with its toe moved to where the profile turns down, away from the flank.

    Seen from above the table, a heap's flank is tangent to the outline of its
    footprint: below the toe the profile bends away along that outline, steeper and
    steeper down to vertical at the footprint's side (and the surface the heap stands
    on is not the lowest edge of the heap in the image). The profile's local slope,
    fitted over ``smooth`` points (a few grains), is compared with the flank's
    ``slope`` (dv/du of its straight part); the toe is the first point from which it
    stays more than ``steeper_deg`` steeper all the way out. A flank that never turns
    down keeps its toe. ``bed_v`` becomes the toe's height.
    """
    from dataclasses import replace

    end = flank.toe_index + 1
    u, v = flank.u[:end], flank.v[:end]
    n = max(3, min(int(smooth), u.size))
    if u.size < n + 2:
        return flank
    # Least-squares slope of v on u over each run of n points (cumulative sums).
    c = [np.concatenate([[0.0], np.cumsum(a)]) for a in (u, v, u * u, u * v)]
    i = np.arange(u.size - n + 1)
    su, sv, suu, suv = (cc[i + n] - cc[i] for cc in c)
    den = n * suu - su * su
    local = np.where(den > 0, (n * suv - su * sv) / np.where(den > 0, den, 1.0), 0.0)
    # Descent outwards from the apex, as an angle (both sides: positive going down).
    outward = np.sign(u[-1] - u[0]) or 1.0
    fall = np.degrees(np.arctan(-local * outward))
    flank_fall = np.degrees(np.arctan(abs(slope)))
    out = fall > flank_fall + steeper_deg
    stays = np.flip(np.logical_and.accumulate(np.flip(out)))
    start = flank.level_index(0.5)  # (the rounded apex also leaves the line)
    cand = np.flatnonzero(stays[start:])
    if cand.size == 0:
        return flank
    toe = int(start + cand[0])
    return replace(flank, toe_index=toe, bed_v=float(flank.vs[toe]))
