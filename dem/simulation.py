"""``Simulation``: the Python side of the engine (state, bodies, walls, factories, run, I/O).

Python holds the structure-of-arrays state and decides *when* things happen (insertions,
progress reports, neighbour-list rebuilds, checks); :func:`dem.engine.run_chunk` does the steps,
many per call.
"""

from __future__ import annotations

import json
import math
import os
import platform
import time
import warnings
from contextlib import contextmanager
from pathlib import Path

import numba
import numpy as np

from dem import quaternion as quat
from dem.clump import ClumpTemplate
from dem.engine import (
    N_HIST,
    N_SLOT,
    STATUS_ALONE,
    STATUS_REBUILD,
    chunk_sync,
    kinetic_energy,
    last_step_moved,
    place_all_spheres,
    run_chunk,
)
from dem.factory import Factory, region_from_dict
from dem.grid import build_pairs
from dem.materials import (
    P_DEFINED,
    ContactModel,
    Interaction,
    Material,
    pair_table,
    rayleigh_time_step,
)
from dem.ordering import cell_order, id_order, inverse, remap_pair_history, sphere_permutation
from dem.tuning import ThreadChooser
from dem.walls import LinearMotion, near_walls, wall_from_dict, wall_offsets, wall_to_dict

STATE_VERSION = 2  # 2: bodies sorted in space, with their ids (``bid``)


class DemError(RuntimeError):
    """The simulation cannot go on (e.g. unphysical overlaps); the message says why and what to
    try."""


class DemWarning(UserWarning):
    """A setting that is likely to give wrong results (e.g. a time step too large)."""


def _zeros_aligned(shape, align=64):
    """Zeros whose rows start on cache-line boundaries (a 64-byte slot row then fills one line,
    and two threads writing neighbouring rows never share a line)."""
    n = int(np.prod(shape))
    buf = np.zeros(n + align // 8)
    off = (-buf.ctypes.data % align) // 8
    return buf[off:off + n].reshape(shape)


@contextmanager
def _numba_threads(n):
    """Numba's thread count set to ``n`` for a block, then back to what it was."""
    before = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        yield
    finally:
        numba.set_num_threads(before)


def _slot_rows(buf, rows):
    """``(buffer, rows [:rows] of it)``: the slot rows of a new list, taken from the
    cache-line-aligned ``buf`` while it has room, else from a new one half as large again.

    Reused, not zeroed, because the kernel writes every slot in the first step after a build
    (every pair starts active); a fresh zeroed array cost 80 us a rebuild in page faults."""
    if buf is None or buf.shape[0] < rows:
        buf = _zeros_aligned((rows + rows // 2 + 16, N_SLOT))
    return buf, buf[:rows]


def _versions():
    try:
        from reposekit.io import versions

        return versions()
    except Exception:  # pragma: no cover - dem used without reposekit
        import dem

        return {"python": platform.python_version(), "numpy": np.__version__,
                "numba": numba.__version__, "dem": dem.__version__}


def _arr(a, shape, name, dtype=float):
    x = np.asarray(a, dtype=dtype)
    try:
        x = np.broadcast_to(x, shape).copy()
    except ValueError:
        raise ValueError(f"{name} must have shape {shape}, got {np.shape(a)}") from None
    if dtype is float and not np.all(np.isfinite(x)):
        raise ValueError(f"{name} must be finite")
    return x


class Simulation:
    """A DEM system: materials, bodies (spheres and clumps), walls, factories and time.

    Parameters
    ----------
    materials : list of Material
    interactions : dict
        ``{(name_a, name_b): Interaction}`` for every pair of materials that can touch.
    model : ContactModel, optional
    gravity : 3 floats
    dt : float, optional
        Time step; ``None`` chooses ``dt_fraction`` times the Rayleigh time of the smallest
        sphere present (or to come from a factory) when the first run starts.
    domain : ((xmin, ymin, zmin), (xmax, ymax, zmax)), optional
        Bookkeeping only (saved with the state): the neighbour grid follows the particles.
    seed : int
        Seeds random orientations (factories have their own seeds).
    threads : int, optional
        Threads for this simulation's steps (1 to numba's ``NUMBA_NUM_THREADS``). ``None``
        (default): chosen as it runs, among numba's current thread count and its halvings,
        by measured speed (:mod:`dem.tuning`); results are the same bits on any count.
    skin : float, optional
        Verlet skin of the neighbour list; default 0.4 times the smallest radius.
    dt_fraction : float
        Fraction of the Rayleigh time used when ``dt`` is None (EDEM advises 0.2-0.4).
    max_overlap : float
        Relative overlap (overlap / smaller radius) beyond which the run stops with
        :class:`DemError`: far past any physical contact, an unstable step.
    overlap_warning : float
        Relative overlap beyond which a :class:`DemWarning` is given (once): past Hertz's
        small-strain range. Brief impacts of soft seeds reach it with a stable step (the
        10-sphere seeds of the paper's full case: 11.6 % in their first fall onto the plate).
    chunk : int
        Most steps per numba call (between Python checks).
    sort_every : int
        Re-sort the bodies in memory by position every this many steps (0: never). Each
        thread then works on one slab of the packing (see :mod:`dem.ordering`); bodies keep
        their ids, and the accessors return arrays in id order.
    """

    def __init__(self, materials, interactions, model=None, gravity=(0.0, 0.0, -9.81),
                 dt=None, domain=None, seed=0, threads=None, skin=None, dt_fraction=0.2,
                 max_overlap=0.25, overlap_warning=0.1, chunk=2000, sort_every=1000):
        self.materials = list(materials)
        if not self.materials or not all(isinstance(m, Material) for m in self.materials):
            raise TypeError("materials must be a non-empty list of dem.Material")
        self.interactions = {tuple(k): v for k, v in dict(interactions).items()}
        self.model = model if model is not None else ContactModel()
        if not isinstance(self.model, ContactModel):
            raise TypeError("model must be a dem.ContactModel")
        self._tab = pair_table(self.materials, self.interactions, self.model)
        self.gravity = _arr(gravity, (3,), "gravity")
        self.domain = None if domain is None else [list(map(float, domain[0])),
                                                   list(map(float, domain[1]))]
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.threads = None if threads is None else int(threads)
        if self.threads is not None and not 1 <= self.threads <= numba.config.NUMBA_NUM_THREADS:
            raise ValueError(f"threads={threads}: numba runs 1 to "
                             f"{numba.config.NUMBA_NUM_THREADS} threads on this machine "
                             "(NUMBA_NUM_THREADS)")
        self._chooser = None  # a ThreadChooser when threads is None, made at the first step
        self.dt_fraction = float(dt_fraction)
        self.max_overlap = float(max_overlap)
        self.overlap_warning = float(overlap_warning)
        if not 0.0 < self.overlap_warning <= self.max_overlap:
            raise ValueError(f"need 0 < overlap_warning <= max_overlap, got {overlap_warning} "
                             f"and {max_overlap}")
        self._warned_overlap = False
        self.chunk = int(chunk)
        self.sort_every = int(sort_every)
        if self.sort_every < 0:
            raise ValueError(f"sort_every must be >= 0, got {sort_every}")
        self._sorted_at = -1
        self._one_block = False  # set when this runtime's threads cannot run side by side
        self._threads_used = None
        self._warned_fast = False
        self._skin = None if skin is None else float(skin)
        self._dt = None if dt is None else float(dt)
        self._dt_user = self._dt is not None
        if self._dt is not None and not self._dt > 0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self._time = 0.0
        self.step_count = 0
        self._steps_at_t0 = 0
        self._t0 = 0.0
        # bodies
        self.bx = np.zeros((0, 3))
        self.bv = np.zeros((0, 3))
        self.bL = np.zeros((0, 3))
        self.bw = np.zeros((0, 3))
        self.bq = np.zeros((0, 4))
        self.bqc = np.zeros((0, 4))  # principal -> template frame, per body
        self.bm = np.zeros(0)
        self.binv = np.zeros((0, 3))
        self.bsph = np.zeros(0, np.int64)
        self.bF = np.zeros((0, 3))
        self.bT = np.zeros((0, 3))
        self.broll = np.zeros(0)
        self.bfirst = np.zeros(1, np.int64)
        self.bmat = np.zeros(0, np.int64)
        self.bid = np.zeros(0, np.int64)  # id of the body stored at each index
        # spheres
        self.sx = np.zeros((0, 3))
        self.soff = np.zeros((0, 3))
        self.sr = np.zeros(0)
        self.smat = np.zeros(0, np.int64)
        self.sbody = np.zeros(0, np.int64)
        # walls
        self.walls = []  # (geometry, material name, motion)
        self.wtype = np.zeros(0, np.int64)
        self.wgeom = np.zeros((0, 12))
        self.wmot = np.zeros((0, 5))
        self.wmat = np.zeros(0, np.int64)
        self.whist = np.zeros((0, 0, N_HIST))
        self.wf = np.zeros((0, 0, 3))
        self.wc = np.zeros((0, 0, 3))
        self.wt = np.zeros((0, 0, 3))
        self.wovl = np.zeros(0)
        self.factories = []
        self._factory_next = []
        self._keys = np.zeros(0, np.int64)
        self._phist = np.zeros((0, N_HIST))
        self._sout_buf = self._wout_buf = None  # see _slot_rows
        self._dirty = True
        self.max_overlap_seen = 0.0

    # ------------------------------------------------------------------ materials
    def _mat_index(self, name):
        for i, m in enumerate(self.materials):
            if m.name == name:
                return i
        raise ValueError(f"unknown material {name!r}; known: {[m.name for m in self.materials]}")

    # ------------------------------------------------------------------ bodies
    @property
    def n_bodies(self):
        return int(self.bx.shape[0])

    @property
    def n_spheres(self):
        return int(self.sx.shape[0])

    def add_spheres(self, positions, radii, material="seed", velocities=None, omegas=None):
        """Add free spheres; returns their body ids (array)."""
        x = np.atleast_2d(np.asarray(positions, float))
        n = x.shape[0]
        x = _arr(x, (n, 3), "positions")
        r = _arr(radii, (n,), "radii")
        if np.any(r <= 0):
            raise ValueError("sphere radii must be > 0")
        mi = self._mat_index(material)
        rho = self.materials[mi].density
        m = 4.0 / 3.0 * math.pi * r**3 * rho
        inertia = 0.4 * m * r**2
        v = _arr(0.0 if velocities is None else velocities, (n, 3), "velocities")
        w = _arr(0.0 if omegas is None else omegas, (n, 3), "omegas")
        q = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
        return self._append(x, v, w * inertia[:, None], q, q.copy(), m,
                            np.repeat(1.0 / inertia[:, None], 3, axis=1), np.ones(n, np.int64),
                            np.full(n, mi), [np.zeros((1, 3))] * n, [r[i:i + 1] for i in range(n)])

    def add_clumps(self, template, positions, orientations=None, material="seed",
                   velocities=None, omegas=None):
        """Add rigid clumps of ``template``; ``positions`` are the centres of mass.

        ``orientations`` are quaternions ``(w, x, y, z)`` turning the template frame into the
        world frame; ``None`` draws uniformly random ones with the simulation's seed.
        Returns their body ids.
        """
        if not isinstance(template, ClumpTemplate):
            raise TypeError("template must be a dem.ClumpTemplate")
        x = np.atleast_2d(np.asarray(positions, float))
        n = x.shape[0]
        x = _arr(x, (n, 3), "positions")
        if orientations is None:
            qu = quat.random_quaternions(n, self.rng)
        else:
            qu = _arr(np.atleast_2d(orientations), (n, 4), "orientations")
            nq = np.linalg.norm(qu, axis=1)
            if np.any(nq == 0):
                raise ValueError("orientation quaternions must not be zero")
            qu = qu / nq[:, None]
        mi = self._mat_index(material)
        rho = self.materials[mi].density
        mass = template.mass(rho)
        mom = template.inertia(rho)
        qc = np.tile(template.principal_quaternion, (n, 1))
        q = quat.multiply(qu, qc)
        v = _arr(0.0 if velocities is None else velocities, (n, 3), "velocities")
        w = _arr(0.0 if omegas is None else omegas, (n, 3), "omegas")
        rot = quat.as_matrix(q)
        L = np.einsum("nij,j,nkj,nk->ni", rot, mom, rot, w)  # R I R^T w
        single = template.n_spheres == 1
        return self._append(x, v, L, q, qc, np.full(n, mass), np.tile(1.0 / mom, (n, 1)),
                            np.full(n, 1 if single else 0, np.int64), np.full(n, mi),
                            [template.body_centers] * n, [template.radii] * n)

    def _append(self, x, v, L, q, qc, m, inv, sph, mat, offsets, radii):
        n = x.shape[0]
        first = self.n_bodies
        ns0 = self.n_spheres
        counts = np.array([len(r) for r in radii], np.int64)
        self.bx = np.concatenate([self.bx, x])
        self.bv = np.concatenate([self.bv, v])
        self.bL = np.concatenate([self.bL, L])
        self.bq = np.concatenate([self.bq, q])
        self.bqc = np.concatenate([self.bqc, qc])
        self.bm = np.concatenate([self.bm, m])
        self.binv = np.concatenate([self.binv, inv])
        self.bsph = np.concatenate([self.bsph, sph])
        self.bF = np.concatenate([self.bF, m[:, None] * self.gravity[None, :]])
        self.bT = np.concatenate([self.bT, np.zeros((n, 3))])
        self.broll = np.concatenate([self.broll, np.zeros(n)])
        self.bmat = np.concatenate([self.bmat, mat.astype(np.int64)])
        self.bid = np.concatenate([self.bid, np.arange(first, first + n)])
        self.bfirst = np.concatenate([self.bfirst, self.bfirst[-1] + np.cumsum(counts)])
        self.bw = np.concatenate([self.bw, np.zeros((n, 3))])
        nsn = int(counts.sum())
        self.soff = np.concatenate([self.soff, np.concatenate(offsets)])
        self.sr = np.concatenate([self.sr, np.concatenate(radii)])
        self.smat = np.concatenate([self.smat, np.repeat(mat.astype(np.int64), counts)])
        self.sbody = np.concatenate([self.sbody, np.repeat(np.arange(first, first + n), counts)])
        self.sx = np.concatenate([self.sx, np.zeros((nsn, 3))])
        nw = len(self.walls)
        self.whist = np.concatenate([self.whist, np.zeros((nsn, nw, N_HIST))])
        self.wf = np.concatenate([self.wf, np.zeros((nsn, nw, 3))])
        self.wc = np.concatenate([self.wc, np.zeros((nsn, nw, 3))])
        self.wt = np.concatenate([self.wt, np.zeros((nsn, nw, 3))])
        place_all_spheres(self.bx, self.bq, self.bsph, self.bfirst, self.sx, self.soff)
        self._update_omega()
        self._check_pairs_defined(ns0)
        self._dirty = True
        return np.arange(first, first + n)

    def _update_omega(self):
        rot = quat.as_matrix(self.bq)
        lb = np.einsum("nji,nj->ni", rot, self.bL) * self.binv
        self.bw = np.einsum("nij,nj->ni", rot, lb)

    def _check_pairs_defined(self, ns0=0):
        mats = np.unique(self.smat)
        for a in mats:
            for b in mats:
                if not self._tab[a, b, P_DEFINED]:
                    raise ValueError(f"no Interaction given for materials "
                                     f"({self.materials[a].name!r}, {self.materials[b].name!r})")
            for w in np.unique(self.wmat):
                if not self._tab[a, w, P_DEFINED]:
                    raise ValueError(f"no Interaction given for materials "
                                     f"({self.materials[a].name!r}, {self.materials[w].name!r})")

    # ------------------------------------------------------------------ walls
    def add_wall(self, geometry, material="steel", motion=None):
        """Add a wall primitive (Plane, Plate, CylinderShell); returns its id."""
        motion = motion if motion is not None else LinearMotion()
        if not isinstance(motion, LinearMotion):
            raise TypeError("motion must be a dem.LinearMotion")
        wtype, g = geometry.row()
        mi = self._mat_index(material)
        self.walls.append((geometry, material, motion))
        self.wtype = np.append(self.wtype, wtype).astype(np.int64)
        self.wgeom = np.vstack([self.wgeom, g])
        self.wmot = np.vstack([self.wmot, motion.row()])
        self.wmat = np.append(self.wmat, mi).astype(np.int64)
        ns = self.n_spheres
        self.whist = np.concatenate([self.whist, np.zeros((ns, 1, N_HIST))], axis=1)
        self.wf = np.concatenate([self.wf, np.zeros((ns, 1, 3))], axis=1)
        self.wc = np.concatenate([self.wc, np.zeros((ns, 1, 3))], axis=1)
        self.wt = np.concatenate([self.wt, np.zeros((ns, 1, 3))], axis=1)
        self._check_pairs_defined()
        self._dirty = True
        return len(self.walls) - 1

    def set_wall_motion(self, w, motion):
        """Replace wall ``w``'s prescribed motion from now on (e.g. start lifting a cylinder
        once the fill has settled). The motion's displacement is measured from the wall's
        original position, so give a motion that is zero up to now to avoid a jump."""
        if not isinstance(motion, LinearMotion):
            raise TypeError("motion must be a dem.LinearMotion")
        jump = motion.displacement(self.time) - self.wall_displacement(w)
        if np.any(np.abs(jump) > 1e-12):
            raise ValueError(f"the new motion of wall {w} would move it by {jump} m at once; "
                             "start it at or after the current time")
        geom, material, _ = self.walls[w]
        self.walls[w] = (geom, material, motion)
        self.wmot[w] = motion.row()
        self._dirty = True

    def wall_force(self, w):
        """Force (3,) the particles exert on wall ``w`` at the last step."""
        return -self.wf[:, w, :].sum(axis=0)

    def wall_torque(self, w):
        """Torque (3,) the particles exert on wall ``w`` at the last step, about the wall's
        reference point (plane point, plate centre, cylinder base centre) as moved."""
        ref = self.wall_reference(w)
        f = self.wf[:, w, :]
        lever = self.wc[:, w, :] - ref
        active = np.any(f != 0, axis=1)
        return -(np.cross(lever[active], f[active]).sum(axis=0) + self.wt[active, w, :].sum(0))

    def wall_reference(self, w):
        """Current position of wall ``w``'s reference point."""
        geom, _, motion = self.walls[w]
        return geom.reference() + motion.displacement(self.time)

    def wall_displacement(self, w):
        return self.walls[w][2].displacement(self.time)

    # ------------------------------------------------------------------ factories
    def add_factory(self, factory):
        if not isinstance(factory, Factory):
            raise TypeError("factory must be a dem.Factory")
        mi = self._mat_index(factory.material)
        for a in [mi]:
            for b in set(self.smat.tolist()) | {mi}:
                if not self._tab[a, b, P_DEFINED]:
                    raise ValueError(f"no Interaction for materials ({factory.material!r}, "
                                     f"{self.materials[b].name!r})")
        self.factories.append(factory)
        self._factory_next.append(max(factory.start, self.time))
        return len(self.factories) - 1

    def _insert(self, f):
        placed = f.place(self.time, self.sx, self.sr)
        for k, x in placed:
            t = f.templates[k]
            v = np.broadcast_to(np.asarray(f.velocity, float), x.shape)
            if isinstance(t, ClumpTemplate):
                q = quat.random_quaternions(len(x), f.rng)
                self.add_clumps(t, x, q, material=f.material, velocities=v)
            else:
                self.add_spheres(x, np.full(len(x), t), material=f.material, velocities=v)

    # ------------------------------------------------------------------ time step
    @property
    def rayleigh_dt(self):
        """Rayleigh time of the smallest sphere (present or from a factory), with its material."""
        best = math.inf
        for mi in np.unique(self.smat):
            r = self.sr[self.smat == mi].min()
            best = min(best, rayleigh_time_step(r, self.materials[mi]))
        for f in self.factories:
            mat = self.materials[self._mat_index(f.material)]
            for t in f.templates:
                r = t.radii.min() if isinstance(t, ClumpTemplate) else t
                best = min(best, rayleigh_time_step(r, mat))
        return best

    @property
    def dt(self):
        if self._dt is None:
            tr = self.rayleigh_dt
            if not math.isfinite(tr):
                raise DemError("dt is not set and there are no particles to choose it from; "
                               "add bodies or a factory first, or pass dt")
            self._dt = self.dt_fraction * tr
        return self._dt

    @property
    def time(self):
        return self._time

    @property
    def skin(self):
        if self._skin is None:
            rmin = [self.sr.min()] if self.n_spheres else []
            for f in self.factories:
                for t in f.templates:
                    rmin.append(t.radii.min() if isinstance(t, ClumpTemplate) else t)
            self._skin = 0.4 * min(rmin) if rmin else 1e-3
        return self._skin

    def _check_dt(self):
        tr = self.rayleigh_dt
        if self._dt_user and math.isfinite(tr) and self._dt > 0.4 * tr:
            warnings.warn(f"time step {self._dt:.3g} s is {self._dt / tr:.0%} of the Rayleigh "
                          f"time {tr:.3g} s (above 40 %): contacts may be unstable; use "
                          f"dt <= {0.2 * tr:.3g} s", DemWarning, stacklevel=3)

    # ------------------------------------------------------------------ running
    def _rebuild(self):
        n = self._thread_count()
        with _numba_threads(n):
            pi, pj, keys, hist, sps, pslot = build_pairs(self.sx, self.sr, self.sbody,
                                                         self.skin, self._keys, self._phist, n)
        self._pi, self._pj, self._keys, self._phist = pi, pj, keys, hist
        self._sp_start, self._pslot = sps, pslot
        m = len(pi)
        self._sout_buf, self._sout = _slot_rows(self._sout_buf, 2 * m)
        self._pact = np.ones(m, np.int64)  # first evaluation clears stale history
        self._povl = np.zeros(m)
        self._xbuild = self.sx.copy()
        self._wn_start, self._wn_sphere, self._wn_wall = near_walls(
            self.sx, self.sr, self.skin, self.wtype, self.wgeom, self.wmot, self._time)
        self._wout_buf, self._wout = _slot_rows(self._wout_buf, len(self._wn_sphere))
        self.wovl = np.zeros(len(self._wn_sphere))
        self._wbuild = wall_offsets(self.wmot, self._time)
        self._dirty = False

    _BODY_ARRAYS = ("bx", "bv", "bL", "bw", "bq", "bqc", "bm", "binv", "bsph", "bF", "bT",
                    "broll", "bmat", "bid")
    _SPHERE_ARRAYS = ("sx", "soff", "sr", "smat", "whist", "wf", "wc", "wt")

    def _thread_count(self):
        """Threads (blocks) for the next kernel call and rebuild."""
        if self._one_block:
            return 1
        if self.threads is not None:
            return self.threads
        if self._chooser is None:
            self._chooser = ThreadChooser(numba.get_num_threads())
        return self._chooser.next()

    @property
    def threads_used(self):
        """The thread count of the last kernel call (see ``threads``)."""
        return self._threads_used

    def _sort_due(self):
        return (self.sort_every > 0 and self.n_bodies > 1 and self._sorted_at != self.step_count
                and self.step_count % self.sort_every == 0)

    def _sort_bodies(self):
        """Reorder the storage by position (a stable sort: sorted bodies stay put).

        Done at fixed step counts only (multiples of ``sort_every``), never when a save or a
        rebuild happens, so that a run gives the same bits however it is split or saved.
        """
        self._sorted_at = self.step_count
        perm = cell_order(self.bx, 2.0 * float(self.sr.max()) + self.skin)
        if np.array_equal(perm, np.arange(len(perm))):
            return
        sperm, first = sphere_permutation(perm, self.bfirst)
        for k in self._BODY_ARRAYS:
            setattr(self, k, np.ascontiguousarray(getattr(self, k)[perm]))
        for k in self._SPHERE_ARRAYS:
            setattr(self, k, np.ascontiguousarray(getattr(self, k)[sperm]))
        self.sbody = np.repeat(np.arange(self.n_bodies), np.diff(first))
        self.bfirst = first
        self._keys, self._phist = remap_pair_history(self._keys, self._phist, inverse(sperm))
        self._dirty = True

    def _advance(self, nsteps):
        if self.sort_every > 0:  # stop at the next sorting step
            nsteps = min(nsteps, self.sort_every - self.step_count % self.sort_every)
        trigger = self._rebuild_trigger()
        while True:
            blocks = self._thread_count()
            sync = chunk_sync(blocks)  # zeroed barrier counters, result and travel flags
            started = time.perf_counter()
            with _numba_threads(blocks):
                done, status = run_chunk(
                    nsteps, self._time, self.dt, self.gravity, self.skin, trigger, blocks, sync,
                    self.bx, self.bv, self.bL, self.bw, self.bq, self.bm, self.binv, self.bsph,
                    self.bF, self.bT, self.broll, self.bfirst,
                    self.sx, self.soff, self.sr, self.smat, self.sbody, self._xbuild,
                    self._pi, self._pj, self._pslot, self._phist, self._sout, self._pact,
                    self._povl, self._sp_start,
                    self.wtype, self.wgeom, self.wmot, self.wmat, self.whist, self.wf, self.wc,
                    self.wt, self.wovl, self._wn_start, self._wn_sphere, self._wn_wall, self._wout,
                    self._wbuild,
                    self._tab, self.model.rolling_code,
                    1 if self.model.limit_force else 0)
            if status != STATUS_ALONE:
                break
            if blocks == 1:  # one block always meets itself: this would be a bug
                raise RuntimeError("dem.engine.run_chunk could not start on one thread")
            warnings.warn(f"the {blocks} threads of numba's {numba.threading_layer()!r} "
                          "threading layer did not run side by side; this simulation goes on "
                          "on one thread (NUMBA_THREADING_LAYER=omp runs them together)",
                          DemWarning, stacklevel=4)
            self._one_block = True
        self._threads_used = blocks
        if self._chooser is not None:
            self._chooser.record(blocks, done, time.perf_counter() - started)
        self.step_count += done
        self._time = self._t0 + (self.step_count - self._steps_at_t0) * self.dt
        ov = max(self._povl.max(initial=0.0), self.wovl.max(initial=0.0))
        self.max_overlap_seen = max(self.max_overlap_seen, ov)
        if ov > self.max_overlap or not np.all(np.isfinite(self.bx)):
            raise DemError(
                f"unphysical overlap at t = {self._time:.6g} s: {ov:.1%} of a radius (limit "
                f"{self.max_overlap:.0%}). Try a smaller time step (now {self.dt:.3g} s, "
                f"Rayleigh {self.rayleigh_dt:.3g} s), stiffer materials (higher shear modulus), "
                "slower walls or insertion without initial overlaps.")
        if ov > self.overlap_warning and not self._warned_overlap:
            self._warned_overlap = True
            warnings.warn(f"an overlap of {ov:.1%} of a radius at t = {self._time:.6g} s, past "
                          f"{self.overlap_warning:.0%}, where Hertz's small-strain contact holds "
                          "well; brief impacts of soft particles reach this with a stable step, "
                          "lasting ones mean too soft a material or too fast a wall",
                          DemWarning, stacklevel=4)
        self._povl[:] = 0.0
        self.wovl[:] = 0.0
        if status == STATUS_REBUILD or last_step_moved(sync, done, blocks):
            self._dirty = True
        return done

    def _rebuild_trigger(self):
        """The travel of a sphere since the last build that makes the next call rebuild.

        The engine acts on a sphere's travel one step late, so a list serves up to the trigger
        plus two steps' travel, and is exact while that stays within half the skin. The
        trigger is 0.4 skin while no sphere moves more than 0.04 skin a step (all stable
        granular steps), else lowered to ``0.5 skin - 2.5 s`` for the fastest step ``s`` now
        (a margin for speeding up within the call), down to 0.1 skin. Beyond, a warning
        (once): the list may miss contacts."""
        if self.n_spheres == 0:
            return 0.4 * self.skin
        b = self.sbody
        speed = (np.sqrt(np.einsum("ij,ij->i", self.bv, self.bv))[b]
                 + np.sqrt(np.einsum("ij,ij->i", self.bw, self.bw))[b]
                 * np.sqrt(np.einsum("ij,ij->i", self.soff, self.soff)))
        fastest = float(speed.max()) * self.dt
        if fastest <= 0.04 * self.skin:
            return 0.4 * self.skin
        trigger = 0.5 * self.skin - 2.5 * fastest
        if trigger < 0.1 * self.skin:
            trigger = 0.1 * self.skin
            if not self._warned_fast:
                self._warned_fast = True
                warnings.warn(f"a sphere moves {fastest:.3g} m a step, more than 0.16 skin "
                              f"({0.16 * self.skin:.3g} m): the neighbour list may miss "
                              "contacts; use a smaller dt or a larger skin", DemWarning,
                              stacklevel=4)
        return trigger

    def _prepare(self):
        if self._t0 == 0.0 and self.step_count == 0:
            self._check_dt()
        _ = self.dt
        if self._sort_due():
            self._sort_bodies()
        if self._dirty:
            self._rebuild()

    def run(self, duration, progress=None):
        """Advance by ``duration`` seconds.

        ``progress``: ``True`` shows a tqdm bar; a callable gets ``(time, info)`` about every
        1 % of the run (info: step, bodies, kinetic_energy, max_overlap, threads).
        """
        if duration < 0:
            raise ValueError("duration must be >= 0")
        return self._run_steps(int(round(duration / self.dt)), progress)

    def _run_steps(self, nsteps_total, progress=None):
        target = self.step_count + nsteps_total
        bar = None
        if progress is True:
            from tqdm.auto import tqdm

            bar = tqdm(total=nsteps_total, unit="step", desc="dem")
            cb = None
        else:
            cb = progress
        report_every = max(1, nsteps_total // 100)
        next_report = self.step_count + report_every
        try:
            while self.step_count < target:
                # insertions due now
                for k, f in enumerate(self.factories):
                    if self._time >= self._factory_next[k] - 0.5 * self.dt:
                        self._insert(f)
                        self._factory_next[k] = f.next_time(self._time)
                self._prepare()
                stop = target
                for nt in self._factory_next:
                    if math.isfinite(nt):
                        k = self._steps_at_t0 + int(math.ceil((nt - self._t0) / self.dt - 1e-9))
                        if k > self.step_count:
                            stop = min(stop, k)
                if cb is not None:
                    stop = min(stop, next_report)
                n = int(min(stop - self.step_count, self.chunk))
                before = self.step_count
                self._advance(max(n, 1))
                if bar is not None:
                    bar.update(self.step_count - before)
                if cb is not None and self.step_count >= next_report:
                    next_report += report_every
                    cb(self._time, {"step": self.step_count, "bodies": self.n_bodies,
                                    "kinetic_energy": self.kinetic_energy(),
                                    "max_overlap": self.max_overlap_seen,
                                    "threads": self._threads_used})
        finally:
            if bar is not None:
                bar.close()
        return self

    def step(self, n=1):
        """Advance exactly ``n`` steps (no factory insertions); returns ``self``."""
        target = self.step_count + int(n)
        while self.step_count < target:
            self._prepare()
            self._advance(int(min(target - self.step_count, self.chunk)))
        return self

    def run_until_settled(self, ke_threshold, max_time, check_every=0.01, min_time=0.0,
                          progress=None):
        """Run until the kinetic energy is below ``ke_threshold`` (J) and every factory is done,
        checking every ``check_every`` s, for at most ``max_time`` s. Returns the time run."""
        start = self._time
        start_step = self.step_count
        max_steps = int(round(max_time / self.dt))
        check = max(1, int(round(check_every / self.dt)))
        while self.step_count - start_step < max_steps:
            self._run_steps(min(check, max_steps - (self.step_count - start_step)), progress)
            done = all(f.inserted >= f.count for f in self.factories)
            if (done and self._time - start >= min_time
                    and self.kinetic_energy() < ke_threshold):
                break
        return self._time - start

    # ------------------------------------------------------------------ state
    def kinetic_energy(self):
        return float(kinetic_energy(self.bv, self.bL, self.bw, self.bm))

    def contact_count(self):
        """Sphere-sphere contacts: overlapping pairs of the current positions.

        Counted from the positions over the pair list (which holds every pair that can touch
        until the next rebuild), not from the kernel's contact flags: those are all set after a
        rebuild (by ``save``, say) until the next step evaluates them.
        """
        if not hasattr(self, "_pi"):
            return 0
        d = np.linalg.norm(self.sx[self._pj] - self.sx[self._pi], axis=1)
        return int(np.count_nonzero(d < self.sr[self._pi] + self.sr[self._pj]))

    # The state arrays (``bx``, ``sx``, ...) are in storage order, which the periodic sort
    # changes; these accessors return copies in body-id order (spheres grouped by body id).
    def _by_id(self, a):
        return a[inverse(self.bid)]

    def _spheres_by_id(self, a):
        return a[id_order(self.bid, self.bfirst)[1]]

    def _slots(self, ids):
        ids = np.atleast_1d(np.asarray(ids, int))
        if np.any((ids < 0) | (ids >= self.n_bodies)):
            raise IndexError(f"body ids must be in [0, {self.n_bodies}), got {ids}")
        return inverse(self.bid)[ids]

    def sphere_positions(self):
        return self._spheres_by_id(self.sx)

    def sphere_radii(self):
        return self._spheres_by_id(self.sr)

    def sphere_body(self):
        """Body id of each sphere (in the order of :meth:`sphere_positions`)."""
        return self._spheres_by_id(self.bid[self.sbody])

    def sphere_materials(self):
        return [self.materials[i].name for i in self._spheres_by_id(self.smat)]

    def body_positions(self):
        return self._by_id(self.bx)

    def body_velocities(self):
        return self._by_id(self.bv)

    def body_omegas(self):
        return self._by_id(self.bw)

    def body_forces(self):
        """Total force on each body at the last step (contacts, walls and gravity)."""
        return self._by_id(self.bF)

    def body_masses(self):
        return self._by_id(self.bm)

    def body_angular_momenta(self):
        return self._by_id(self.bL)

    def set_body_velocities(self, ids, velocities):
        """Set the velocities of bodies ``ids``."""
        slots = self._slots(ids)
        self.bv[slots] = _arr(velocities, (len(slots), 3), "velocities")

    def set_body_omegas(self, ids, omegas):
        """Set the world angular velocities of bodies ``ids`` (their angular momenta follow)."""
        slots = self._slots(ids)
        w = _arr(omegas, (len(slots), 3), "omegas")
        rot = quat.as_matrix(self.bq[slots])
        mom = 1.0 / self.binv[slots]
        self.bL[slots] = np.einsum("nij,nj,nkj,nk->ni", rot, mom, rot, w)
        self._update_omega()

    def body_quaternions(self):
        """Orientations (w, x, y, z) turning each body's template frame into the world."""
        return self._by_id(quat.multiply(self.bq, quat.conjugate(self.bqc)))

    # ------------------------------------------------------------------ save / load
    _ARRAYS = ("bx", "bv", "bL", "bw", "bq", "bqc", "bm", "binv", "bsph", "bF", "bT", "broll",
               "bfirst", "bmat", "bid", "sx", "soff", "sr", "smat", "sbody", "whist", "wf",
               "wc", "wt")

    def metadata(self):
        return {
            "format": "dem-state", "state_version": STATE_VERSION,
            "materials": [m.to_dict() for m in self.materials],
            "interactions": [{"pair": list(k), **v.to_dict()}
                             for k, v in self.interactions.items()],
            "model": self.model.to_dict(), "gravity": self.gravity.tolist(), "dt": self.dt,
            "dt_user": self._dt_user, "domain": self.domain, "seed": self.seed,
            "threads": self.threads, "skin": self.skin, "dt_fraction": self.dt_fraction,
            "max_overlap": self.max_overlap, "overlap_warning": self.overlap_warning,
            "chunk": self.chunk,
            "sort_every": self.sort_every, "sorted_at": self._sorted_at,
            "time": self._time, "step_count": self.step_count,
            "n_bodies": self.n_bodies, "n_spheres": self.n_spheres,
            "walls": [{"geometry": wall_to_dict(g), "material": m, "motion": mo.to_dict()}
                      for g, m, mo in self.walls],
            "factories": [dict(f.to_dict(), next=self._factory_next[k],
                               rng_state=f.rng.bit_generator.state)
                          for k, f in enumerate(self.factories)],
            "rng_state": self.rng.bit_generator.state,
            "versions": _versions(),
        }

    def save(self, path):
        """Write ``path.npz`` (arrays, ``allow_pickle=False`` readable) and ``path.json``."""
        base = _base(path)
        if self._dirty and self.n_spheres:
            self._rebuild()  # so the saved contact history matches the current list
        arrays = {k: getattr(self, k) for k in self._ARRAYS}
        arrays["pair_keys"] = self._keys
        arrays["pair_hist"] = self._phist
        import io

        buf = io.BytesIO()
        np.savez(buf, **arrays)
        meta = self.metadata()
        try:
            from reposekit.io import atomic_write_bytes, atomic_write_json

            atomic_write_bytes(base.with_suffix(".npz"), buf.getvalue())
            atomic_write_json(base.with_suffix(".json"), meta)
        except ImportError:  # pragma: no cover
            base.with_suffix(".npz").write_bytes(buf.getvalue())
            base.with_suffix(".json").write_text(json.dumps(meta, indent=2, default=float))
        return base

    @classmethod
    def load(cls, path):
        """Rebuild a Simulation saved by :meth:`save` (continues bit-identically)."""
        state = load_state(path)
        meta = state["metadata"]
        mats = [Material(**m) for m in meta["materials"]]
        inter = {}
        for d in meta["interactions"]:
            d = dict(d)
            pair = tuple(d.pop("pair"))
            inter[pair] = Interaction(**d)
        threads = meta["threads"]
        if threads is not None and threads > numba.config.NUMBA_NUM_THREADS:
            warnings.warn(f"{path}: saved to run on {threads} threads, but numba runs at most "
                          f"{numba.config.NUMBA_NUM_THREADS} here; choosing the count as it runs",
                          DemWarning, stacklevel=2)
            threads = None
        sim = cls(mats, inter, model=ContactModel(**meta["model"]), gravity=meta["gravity"],
                  dt=meta["dt"], domain=meta["domain"], seed=meta["seed"],
                  threads=threads, skin=meta["skin"], dt_fraction=meta["dt_fraction"],
                  max_overlap=meta["max_overlap"],
                  overlap_warning=min(meta.get("overlap_warning", 0.1), meta["max_overlap"]),
                  chunk=meta["chunk"],
                  sort_every=meta.get("sort_every", 0))
        sim._sorted_at = meta.get("sorted_at", -1)
        sim._dt_user = meta["dt_user"]
        for w in meta["walls"]:
            mo = dict(w["motion"])
            mo["stop"] = math.inf if mo["stop"] is None else mo["stop"]
            mo["velocity"] = tuple(mo["velocity"])
            sim.add_wall(wall_from_dict(w["geometry"]), material=w["material"],
                         motion=LinearMotion(**mo))
        for k in cls._ARRAYS:
            setattr(sim, k, np.ascontiguousarray(state[k]))
        sim._keys = state["pair_keys"].astype(np.int64)
        sim._phist = state["pair_hist"].astype(float)
        for fd in meta["factories"]:
            fd = dict(fd)
            inserted, nxt, rs = fd.pop("inserted"), fd.pop("next"), fd.pop("rng_state")
            fd["region"] = region_from_dict(fd["region"])
            fd["templates"] = [ClumpTemplate(t["centers"], t["radii"], t["resolution"],
                                             t["name"]) if isinstance(t, dict) else t
                               for t in fd["templates"]]
            f = Factory(**fd)
            f.inserted = inserted
            f.rng.bit_generator.state = rs
            sim.factories.append(f)
            sim._factory_next.append(math.inf if nxt is None else nxt)
        sim.rng.bit_generator.state = meta["rng_state"]
        sim._time = meta["time"]
        sim.step_count = meta["step_count"]
        sim._t0 = meta["time"]
        sim._steps_at_t0 = meta["step_count"]
        sim._dirty = True
        return sim


def _base(path):
    p = Path(os.fspath(path))
    if p.suffix in (".npz", ".json"):
        p = p.with_suffix("")
    return p


def load_state(path):
    """Arrays and metadata of a saved state, without building a Simulation.

    Returns a dict of the state arrays in storage order (``bx`` body positions, ``bq``
    internal quaternions, ``sx`` sphere positions, ``sr`` radii, ``sbody`` storage index of
    each sphere's body, ``bid`` id of each stored body, ...), ``"metadata"`` (the JSON), and
    in body-id order, as :class:`Simulation`'s accessors give them: ``sphere_positions``,
    ``sphere_radii``, ``sphere_body`` (body ids) and ``body_positions``.
    """
    base = _base(path)
    npz, js = base.with_suffix(".npz"), base.with_suffix(".json")
    for f in (npz, js):
        if not f.is_file():
            raise FileNotFoundError(f"{f}: no such file (a dem state is a .npz + .json pair)")
    try:
        meta = json.loads(js.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{js}: not valid JSON ({exc})") from None
    if meta.get("format") != "dem-state":
        raise ValueError(f"{js}: not a dem state (format {meta.get('format')!r})")
    try:
        with np.load(npz, allow_pickle=False) as z:
            out = {k: z[k] for k in z.files}
    except (ValueError, OSError) as exc:
        raise ValueError(f"{npz}: cannot read the state arrays ({exc})") from None
    out["metadata"] = meta
    if "bid" not in out:  # state_version 1: stored in id order
        out["bid"] = np.arange(len(out["bx"]))
    slots, sperm = id_order(out["bid"], out["bfirst"])
    out["sphere_positions"] = out["sx"][sperm]
    out["sphere_radii"] = out["sr"][sperm]
    out["sphere_body"] = out["bid"][out["sbody"]][sperm]
    out["body_positions"] = out["bx"][slots]
    return out
