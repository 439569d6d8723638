"""Wall primitives (infinite plane, finite rectangular plate, cylinder shell) and their motion.

Each primitive is a small frozen dataclass in Python that packs itself into one row of a float
array; :func:`wall_contact` (numba) gives the overlap, the unit normal (from the wall towards the
sphere centre) and the contact point for a sphere. A wall moves rigidly by a prescribed
:class:`LinearMotion`; its reference point (for the torque the particles exert on it) is the
``point`` of a plane, the ``center`` of a plate and the ``base_center`` of a cylinder.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

W_PLANE, W_PLATE, W_CYLINDER = 0, 1, 2
N_WALL_GEOM = 12


def _vec(v, name, unit=False):
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be 3 finite numbers, got {v!r}")
    if unit:
        n = np.linalg.norm(a)
        if n == 0:
            raise ValueError(f"{name} must not be zero")
        a = a / n
    return a


@dataclass(frozen=True)
class LinearMotion:
    """Translation at constant ``velocity`` (m/s) between times ``start`` and ``stop`` (s)."""

    velocity: tuple = (0.0, 0.0, 0.0)
    start: float = 0.0
    stop: float = math.inf

    def __post_init__(self):
        _vec(self.velocity, "velocity")
        if not self.stop > self.start:
            raise ValueError(f"motion stop ({self.stop}) must be after start ({self.start})")

    def row(self):
        v = _vec(self.velocity, "velocity")
        return np.array([v[0], v[1], v[2], float(self.start), float(self.stop)])

    def displacement(self, t):
        v = _vec(self.velocity, "velocity")
        return v * (min(max(t, self.start), self.stop) - self.start)

    def to_dict(self):
        return {"velocity": list(map(float, self.velocity)), "start": self.start,
                "stop": None if math.isinf(self.stop) else self.stop}


@dataclass(frozen=True)
class Plane:
    """Infinite plane through ``point``; spheres are kept on the side ``normal`` points to."""

    point: tuple
    normal: tuple

    def row(self):
        g = np.zeros(N_WALL_GEOM)
        g[0:3] = _vec(self.point, "plane point")
        g[3:6] = _vec(self.normal, "plane normal", unit=True)
        return W_PLANE, g

    def reference(self):
        return _vec(self.point, "plane point")


@dataclass(frozen=True)
class Plate:
    """Two-sided rectangle ``center + s u + t v``, ``|s| <= half_u``, ``|t| <= half_v``."""

    center: tuple
    u_axis: tuple
    v_axis: tuple
    half_u: float
    half_v: float

    def row(self):
        u = _vec(self.u_axis, "plate u_axis", unit=True)
        v = _vec(self.v_axis, "plate v_axis", unit=True)
        if abs(float(u @ v)) > 1e-9:
            raise ValueError("plate u_axis and v_axis must be perpendicular")
        if not (self.half_u > 0 and self.half_v > 0):
            raise ValueError("plate half sizes must be > 0")
        g = np.zeros(N_WALL_GEOM)
        g[0:3] = _vec(self.center, "plate center")
        g[3:6] = u
        g[6:9] = v
        g[9], g[10] = self.half_u, self.half_v
        return W_PLATE, g

    def reference(self):
        return _vec(self.center, "plate center")


@dataclass(frozen=True)
class CylinderShell:
    """Open thin tube of ``radius`` from ``base_center`` along ``axis`` for ``height``.

    ``inside=True``: the particles belong inside (a sphere whose centre has just crossed the
    shell, by less than its radius, is pushed back in); ``False``: outside. Rims are contacts on
    the end circles.
    """

    base_center: tuple
    axis: tuple = (0.0, 0.0, 1.0)
    radius: float = 0.025
    height: float = 0.1
    inside: bool = True

    def row(self):
        if not (self.radius > 0 and self.height > 0):
            raise ValueError("cylinder radius and height must be > 0")
        g = np.zeros(N_WALL_GEOM)
        g[0:3] = _vec(self.base_center, "cylinder base_center")
        g[3:6] = _vec(self.axis, "cylinder axis", unit=True)
        g[6], g[7], g[8] = self.radius, self.height, 1.0 if self.inside else 0.0
        return W_CYLINDER, g

    def reference(self):
        return _vec(self.base_center, "cylinder base_center")


def wall_to_dict(w):
    d = {k: (list(map(float, v)) if isinstance(v, (tuple, list, np.ndarray)) else v)
         for k, v in asdict(w).items()}
    d["type"] = type(w).__name__
    return d


def wall_from_dict(d):
    d = dict(d)
    kind = d.pop("type")
    cls = {"Plane": Plane, "Plate": Plate, "CylinderShell": CylinderShell}[kind]
    return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()})


@njit(cache=True, inline="always")
def wall_offset(mot, w, t):
    """Displacement at time ``t`` of wall ``w`` with motion rows ``mot``."""
    tc = t
    if tc < mot[w, 3]:
        tc = mot[w, 3]
    if tc > mot[w, 4]:
        tc = mot[w, 4]
    s = tc - mot[w, 3]
    return mot[w, 0] * s, mot[w, 1] * s, mot[w, 2] * s


@njit(cache=True, inline="always")
def wall_velocity(mot, w, t):
    if t >= mot[w, 3] and t < mot[w, 4]:
        return mot[w, 0], mot[w, 1], mot[w, 2]
    return 0.0, 0.0, 0.0


@njit(cache=True)
def wall_contact(wtype, wgeom, w, o0, o1, o2, x0, x1, x2, r):
    """Overlap, normal (wall -> centre) and contact point of a sphere with wall ``w``.

    Returns ``(overlap, n0, n1, n2, c0, c1, c2)``; ``overlap <= 0`` means no contact. ``o`` is the
    wall's current displacement.
    """
    g = (wgeom[w, 0], wgeom[w, 1], wgeom[w, 2], wgeom[w, 3], wgeom[w, 4], wgeom[w, 5],
         wgeom[w, 6], wgeom[w, 7], wgeom[w, 8], wgeom[w, 9], wgeom[w, 10])
    return wall_contact_row(wtype, g, o0, o1, o2, x0, x1, x2, r)


@njit(cache=True)
def wall_contact_row(wtype, g, o0, o1, o2, x0, x1, x2, r):
    """Overlap, normal (wall -> centre) and contact point of a sphere with a wall.

    Returns ``(overlap, n0, n1, n2, c0, c1, c2)``; ``overlap <= 0`` means no contact. ``o`` is the
    wall's current displacement.
    """
    if wtype == W_PLANE:
        n0, n1, n2 = g[3], g[4], g[5]
        d = (x0 - g[0] - o0) * n0 + (x1 - g[1] - o1) * n1 + (x2 - g[2] - o2) * n2
        return r - d, n0, n1, n2, x0 - d * n0, x1 - d * n1, x2 - d * n2
    if wtype == W_PLATE:
        u0, u1, u2 = g[3], g[4], g[5]
        v0, v1, v2 = g[6], g[7], g[8]
        p0, p1, p2 = x0 - g[0] - o0, x1 - g[1] - o1, x2 - g[2] - o2
        s = p0 * u0 + p1 * u1 + p2 * u2
        t = p0 * v0 + p1 * v1 + p2 * v2
        s = min(max(s, -g[9]), g[9])
        t = min(max(t, -g[10]), g[10])
        c0 = g[0] + o0 + s * u0 + t * v0
        c1 = g[1] + o1 + s * u1 + t * v1
        c2 = g[2] + o2 + s * u2 + t * v2
        d0, d1, d2 = x0 - c0, x1 - c1, x2 - c2
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if d >= r:
            return r - d, 0.0, 0.0, 1.0, c0, c1, c2
        if d > 0.0:
            return r - d, d0 / d, d1 / d, d2 / d, c0, c1, c2
        return r, u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0, c0, c1, c2
    # cylinder shell
    a0, a1, a2 = g[3], g[4], g[5]
    rad, hgt, inside = g[6], g[7], g[8]
    p0, p1, p2 = x0 - g[0] - o0, x1 - g[1] - o1, x2 - g[2] - o2
    h = p0 * a0 + p1 * a1 + p2 * a2
    q0, q1, q2 = p0 - h * a0, p1 - h * a1, p2 - h * a2
    rho = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
    if abs(rho - rad) >= r and (h >= -r and h <= hgt + r):
        if h >= 0.0 and h <= hgt:
            return r - abs(rho - rad), 0.0, 0.0, 1.0, x0, x1, x2  # far from the shell
    if rho > 0.0:
        e0, e1, e2 = q0 / rho, q1 / rho, q2 / rho
    else:
        # on the axis: any radial direction
        if abs(a0) < 0.9:
            e0, e1, e2 = 0.0, a2, -a1
        else:
            e0, e1, e2 = -a2, 0.0, a0
        en = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        e0, e1, e2 = e0 / en, e1 / en, e2 / en
    hc = min(max(h, 0.0), hgt)
    c0 = g[0] + o0 + hc * a0 + rad * e0
    c1 = g[1] + o1 + hc * a1 + rad * e1
    c2 = g[2] + o2 + hc * a2 + rad * e2
    if h >= 0.0 and h <= hgt:
        # beside the shell: the normal is radial; a centre that crossed the shell by less than
        # its radius is pushed back to its own side
        if inside > 0.5:
            return r - (rad - rho), -e0, -e1, -e2, c0, c1, c2
        return r - (rho - rad), e0, e1, e2, c0, c1, c2
    d0, d1, d2 = x0 - c0, x1 - c1, x2 - c2
    d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if d >= r or d == 0.0:
        return r - d, 0.0, 0.0, 1.0, c0, c1, c2
    return r - d, d0 / d, d1 / d, d2 / d, c0, c1, c2


@njit(cache=True)
def near_walls(sx, sr, skin, wtype, wgeom, wmot, t):
    """The wall neighbour list: every (sphere, wall) within ``skin`` at time ``t``.

    Returns ``(start, sphere, wall)``: entries sorted by sphere then wall, those of sphere
    ``s`` at ``start[s]:start[s + 1]`` (valid while nothing moved more than ``skin / 2``).
    """
    ns = sx.shape[0]
    nw = wtype.shape[0]
    near = np.zeros((ns, nw), np.bool_)
    for w in range(nw):
        o0, o1, o2 = wall_offset(wmot, w, t)
        for s in range(ns):
            d = wall_contact(wtype[w], wgeom, w, o0, o1, o2, sx[s, 0], sx[s, 1], sx[s, 2],
                             sr[s] + skin)[0]
            near[s, w] = d > 0.0
    start = np.zeros(ns + 1, np.int64)
    for s in range(ns):
        start[s + 1] = start[s] + np.sum(near[s])
    sphere = np.empty(start[ns], np.int64)
    wall = np.empty(start[ns], np.int64)
    k = 0
    for s in range(ns):
        for w in range(nw):
            if near[s, w]:
                sphere[k] = s
                wall[k] = w
                k += 1
    return start, sphere, wall


@njit(cache=True)
def wall_offsets(wmot, t):
    """Displacements ``(n_walls, 3)`` of every wall at time ``t``."""
    out = np.zeros((wmot.shape[0], 3))
    for w in range(wmot.shape[0]):
        out[w, 0], out[w, 1], out[w, 2] = wall_offset(wmot, w, t)
    return out
