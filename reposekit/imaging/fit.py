"""Step 6: robust straight-line fits of flank and base points.

A flank is a function ``v(u)`` (height above the base against the distance along
it), sampled once per pixel column, so its errors are in ``v``: the fit is a
regression of ``v`` on ``u``. Single seeds standing proud of the slope, or a gap
where one rolled away, are outliers, so the fit is an M-estimator: Huber iterations
from the least-squares start, then Tukey's biweight, which gives gross outliers zero
weight (Maronna, Martin & Yohai, *Robust Statistics*, 2006, ch. 4).

Neighbouring profile points are not independent (one grain spans several columns),
so the standard error of the angle is inflated by the integrated autocorrelation
time of the residuals rather than reported as if every column were a new sample.

A flank traced against two backgrounds may be one line shifted between them:
:func:`part_offsets` fits parallel lines, one intercept per part.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["LineFit", "robust_line", "line_clear_of_excursions", "ransac_line", "autocorr_time",
           "part_offsets"]

_MAD_TO_SIGMA = 1.4826


@dataclass
class LineFit:
    """A fitted line ``v = intercept + slope * u`` and its quality.

    Attributes
    ----------
    slope, intercept : float
    angle_deg : float
        ``degrees(arctan(slope))``, signed (positive rises with ``u``).
    se_deg : float
        Standard error of ``angle_deg`` (autocorrelation-corrected).
    rms_px : float
        Root-mean-square residual of the points kept by the fit (weight > 0).
    r2 : float
        Coefficient of determination over the kept points.
    n : int
        Points given to the fit.
    n_eff : float
        Effective number of independent points (``n_kept / tau``).
    inlier : ndarray of bool
        Points with non-zero final weight.
    u_range : tuple of float
        Extent of the kept points along ``u``.
    left_out : ndarray of bool or None
        Points left out as stretches off the line (:func:`line_clear_of_excursions`).
    """

    slope: float
    intercept: float
    angle_deg: float
    se_deg: float
    rms_px: float
    r2: float
    n: int
    n_eff: float
    inlier: np.ndarray = field(repr=False)
    u_range: tuple[float, float] = (np.nan, np.nan)
    left_out: np.ndarray | None = field(default=None, repr=False)

    def predict(self, u):
        return self.intercept + self.slope * np.asarray(u, dtype=float)


def _wls(u, v, w, through=None):
    if through is not None:
        du, dv = u - through[0], v - through[1]
        suu = (w * du * du).sum()
        slope = (w * du * dv).sum() / suu if suu > 0 else 0.0
        return through[1] - slope * through[0], slope
    sw = w.sum()
    um, vm = (w * u).sum() / sw, (w * v).sum() / sw
    du = u - um
    suu = (w * du * du).sum()
    slope = (w * du * (v - vm)).sum() / suu if suu > 0 else 0.0
    return vm - slope * um, slope


def _scale(r, w=None):
    r = r if w is None else r[w > 0]
    s = _MAD_TO_SIGMA * np.median(np.abs(r - np.median(r))) if r.size else 0.0
    return max(float(s), 1e-6)


def _weights(kind: str, z: np.ndarray) -> np.ndarray:
    """IRLS weights of residuals ``z`` in units of the tuning constant times the scale:
    Huber's (1 within, 1 / z beyond) or Tukey's biweight ((1 - z^2)^2 within, 0 beyond)."""
    if kind == "huber":
        return np.where(z <= 1, 1.0, 1.0 / np.maximum(z, 1e-12))
    return np.where(z < 1, (1 - z * z) ** 2, 0.0)


def autocorr_time(r: np.ndarray, max_lag: int | None = None) -> float:
    """Integrated autocorrelation time ``1 + 2 sum rho_k`` of a residual sequence.

    The sum stops at the first non-positive autocorrelation (initial positive
    sequence); the result is at least 1.
    """
    r = np.asarray(r, dtype=float) - np.mean(r)
    n = r.size
    if n < 4:
        return 1.0
    var = float(r @ r) / n
    if var <= 0:
        return 1.0
    max_lag = max_lag or n // 4
    tau = 1.0
    for k in range(1, max_lag + 1):
        rho = float(r[:-k] @ r[k:]) / (n * var)
        if rho <= 0:
            break
        tau += 2.0 * rho
    return tau


def robust_line(u, v, *, loss: str = "tukey", c: float | None = None,
                max_iter: int = 60, init: tuple[float, float] | None = None,
                through: tuple[float, float] | None = None) -> LineFit:
    """Robust regression line of ``v`` on ``u``.

    Parameters
    ----------
    u, v : array_like, shape (n,)
        Points ordered along ``u`` (the order matters only for the
        autocorrelation correction of the standard error).
    loss : {"tukey", "huber", "ls"}
        Tukey biweight (default; Huber iterations first), Huber alone, or ordinary
        least squares.
    c : float, optional
        Tuning constant in units of the robust residual scale; defaults give 95 %
        efficiency under Gaussian noise (4.685 Tukey, 1.345 Huber).
    max_iter : int
        Iteratively reweighted least-squares iterations per stage.
    init : (intercept, slope), optional
        Starting line (e.g. from :func:`ransac_line`); least squares otherwise.
    through : (u0, v0), optional
        Constrain the line to pass through this point (only the slope is fitted).

    Returns
    -------
    LineFit
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    n = u.size
    if n < 3:
        raise ValueError(f"a line fit needs at least 3 points, got {n}")
    w = np.ones(n)
    a, b = init if init is not None else _wls(u, v, w, through)
    stages = {"ls": [], "huber": [("huber", c or 1.345)],
              "tukey": [("huber", 1.345), ("tukey", c or 4.685)]}[loss]
    for kind, k in stages:
        for _ in range(max_iter):
            r = v - (a + b * u)
            s = _scale(r, w if kind == "tukey" else None)
            w_new = _weights(kind, np.abs(r) / (k * s))
            if w_new.sum() < 3 or np.count_nonzero(w_new) < 3:
                break
            a_new, b_new = _wls(u, v, w_new, through)
            done = abs(b_new - b) < 1e-8 * (1 + abs(b)) and abs(a_new - a) < 1e-6 * (1 + abs(a))
            a, b, w = a_new, b_new, w_new
            if done:
                break
    keep = w > 0
    r = v - (a + b * u)
    rk, uk, vk, wk = r[keep], u[keep], v[keep], w[keep]
    rms = float(np.sqrt(np.mean(rk**2)))
    sst = float(np.sum((vk - vk.mean()) ** 2))
    r2 = 1.0 - float(np.sum(rk**2)) / sst if sst > 0 else np.nan
    tau = autocorr_time(rk)
    n_eff = max(keep.sum() / tau, 2.0 + 1e-9)
    # Weighted least-squares variance of the slope, inflated by tau for correlated residuals.
    du = uk - ((wk * uk).sum() / wk.sum() if through is None else through[0])
    suu = float((wk * du * du).sum())
    sigma2 = float((wk * rk * rk).sum()) / max(float(wk.sum()) - 2.0, 1.0)
    se_b = float(np.sqrt(sigma2 / suu * tau)) if suu > 0 else np.inf
    se_deg = float(np.degrees(se_b / (1.0 + b * b)))
    return LineFit(slope=float(b), intercept=float(a), angle_deg=float(np.degrees(np.arctan(b))),
                   se_deg=se_deg, rms_px=rms, r2=float(r2), n=int(n), n_eff=float(n_eff),
                   inlier=keep, u_range=(float(uk.min()), float(uk.max())))


def line_clear_of_excursions(u, v, depart: float, run: int, *, max_left_out: float = 0.4,
                             passes: int = 4) -> LineFit:
    """:func:`robust_line` refitted without the stretches that leave the line.

    A grain standing proud is one point or a few, which the biweight gives no weight.
    A stretch of outline traced on something else (the rim of a cast shadow, a band
    edge of the table, a patch where the heap is of the table's colour) is many
    neighbouring points a little off the line, each too close to it to be an
    outlier, so together they tilt it. From the line most points lie near (RANSAC),
    then from each refit, the perpendicular residuals are averaged
    over ``run`` neighbouring points; where that average departs from the line by more
    than ``depart`` the stretch (widened by ``run`` on each side) is left out and the
    line refitted, up to ``passes`` times. When more than ``max_left_out`` of the points
    would go, the flank is not a line with excursions and the first fit stands.

    Parameters
    ----------
    u, v : array_like
        Points ordered along the flank.
    depart : float
        Departure of a stretch's mean from the line (units of ``v``) that leaves it out.
    run : int
        Points averaged (about two grains of outline).

    Returns
    -------
    LineFit
        ``n`` counts all points given; ``inlier`` is False on the stretches left out
        (``left_out``) as well as on the biweight's outliers.
    """
    from scipy.ndimage import binary_dilation, uniform_filter1d

    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    fit = robust_line(u, v)
    # Stretches are judged first against the line most points lie within half of
    # ``depart`` of: a least-squares or Huber start turns towards a long stretch near
    # an end, which then no longer looks off.
    a, b, _ = ransac_line(u, v, 0.5 * depart)
    run = max(3, int(run))
    out = np.zeros(u.size, bool)
    for _ in range(passes):
        r = (v - (a + b * u)) / np.hypot(1.0, b)
        off = np.abs(uniform_filter1d(r, run, mode="nearest")) > depart
        off = out | (binary_dilation(off, iterations=run) if off.any() else off)
        if off.mean() > max_left_out or (~off).sum() < 10 or np.array_equal(off, out):
            break
        # (what left the line stays out: refitted without it the line turns away from
        # the stretch, and the rest of the stretch shows)
        out = off
        fit = robust_line(u[~out], v[~out])
        a, b = fit.intercept, fit.slope
    if out.any():
        inlier = np.zeros(u.size, bool)
        inlier[~out] = fit.inlier
        fit.inlier, fit.n, fit.left_out = inlier, int(u.size), out
    return fit


def part_offsets(u, v, part, *, c: float = 4.685, max_iter: int = 60
                 ) -> tuple[np.ndarray, np.ndarray, float]:
    """Parallel lines, one per part: ``v = a[part] + b u``, a slope common to all parts.

    A flank traced against two backgrounds (the wall above the table's back edge, the
    table below it) is one straight line, but its outline may be placed a little apart on
    each (its outermost grains stand out against one and not the other): the same line,
    shifted. A single line through both then turns towards the shift, by a degree where
    the shift is a few pixels. Fitting one intercept per part reads the slope from within
    each part alone. Huber iterations from least squares, then Tukey's biweight, as
    :func:`robust_line`.

    Parameters
    ----------
    u, v : array_like, shape (n,)
        Points ordered along ``u``.
    part : array_like of int, shape (n,)
        Each point's part, 0 to ``k - 1``; each must hold at least two points.

    Returns
    -------
    (offsets, offsets_se, se_deg)
        ``a[part] - a[0]`` for every part (``offsets[0] == 0``) and their standard errors,
        and the standard error of the common slope's angle (deg), larger than one line's
        because each part's offset is free (both autocorrelation-corrected).
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    part = np.asarray(part, dtype=int)
    k = int(part.max()) + 1
    X = np.column_stack([u] + [(part == j).astype(float) for j in range(k)])
    w = np.ones(u.size)

    def solve(w):
        sw = np.sqrt(w)
        return np.linalg.lstsq(X * sw[:, None], v * sw, rcond=None)[0]

    beta = solve(w)
    for kind, kk in (("huber", 1.345), ("tukey", c)):
        for _ in range(max_iter):
            r = v - X @ beta
            w_new = _weights(kind, np.abs(r) / (kk * _scale(r, w if kind == "tukey" else None)))
            if any(np.count_nonzero(w_new[part == j]) < 2 for j in range(k)):
                break
            new = solve(w_new)
            done = np.allclose(new, beta, rtol=1e-8, atol=1e-6)
            beta, w = new, w_new
            if done:
                break
    keep = w > 0
    r = v - X @ beta
    tau = autocorr_time(r[keep])
    # The slope's variance from the weighted normal equations, inflated by tau.
    sigma2 = float((w * r * r).sum()) / max(float(w.sum()) - (k + 1), 1.0)
    cov = np.linalg.pinv((X * w[:, None]).T @ X) * sigma2 * tau
    b = float(beta[0])
    se_deg = float(np.degrees(np.sqrt(max(cov[0, 0], 0.0)) / (1.0 + b * b)))
    # var(a_j - a_0) = var a_j + var a_0 - 2 cov(a_j, a_0)
    d = np.diag(cov)[1:]
    se_off = np.sqrt(np.maximum(d + d[0] - 2.0 * cov[1:, 1], 0.0))
    return beta[1:] - beta[1], se_off, se_deg


def ransac_line(u, v, threshold: float, *, n_iter: int = 200, seed: int = 0,
                ) -> tuple[float, float, np.ndarray]:
    """RANSAC line ``v = a + b u``: the two-point line with most points within ``threshold``.

    Returns ``(a, b, inlier)`` where the line is the least-squares refit of the
    inliers. ``seed`` makes the sampling reproducible.
    """
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    n = u.size
    if n < 2:
        raise ValueError("RANSAC needs at least 2 points")
    rng = np.random.default_rng(seed)
    i = rng.integers(0, n, n_iter)
    j = rng.integers(0, n, n_iter)
    ok = u[i] != u[j]
    i, j = i[ok], j[ok]
    if i.size == 0:
        return float(np.median(v)), 0.0, np.ones(n, bool)
    b = (v[j] - v[i]) / (u[j] - u[i])
    a = v[i] - b * u[i]
    res = np.abs(v[None, :] - (a[:, None] + b[:, None] * u[None, :]))
    counts = (res < threshold).sum(axis=1)
    best = int(np.argmax(counts))
    inl = res[best] < threshold
    if inl.sum() >= 2:
        a_fit, b_fit = _wls(u[inl], v[inl], np.ones(inl.sum()))
    else:
        a_fit, b_fit = a[best], b[best]
    return float(a_fit), float(b_fit), inl
