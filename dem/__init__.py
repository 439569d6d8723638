"""dem: a discrete-element engine in numba (Hertz-Mindlin no-slip, spheres and clumps).

Arrays in, arrays out: :class:`Simulation` holds the state; contact laws live in
:mod:`dem.contact`, the neighbour grid in :mod:`dem.grid`, walls in :mod:`dem.walls` and the
integrator in :mod:`dem.engine`. See ``docs/dem.md``.
"""

__version__ = "0.1.0"

import os as _os

import numba as _numba

# The engine opens one parallel region per kernel call; OpenMP starts one far faster than TBB
# (measured 5x on a shared 2-core VM). Prefer it unless the user chose a layer.
if not ({"NUMBA_THREADING_LAYER", "NUMBA_THREADING_LAYER_PRIORITY"} & set(_os.environ)):
    _numba.config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]
# Between kernel calls (rebuilds, Python) OpenMP's idle threads would spin, taking cores from
# whatever else runs: two 2-thread runs side by side on 2 cores took 2.7x as long a step as
# two 1-thread runs, 1.6-2x with passive idle threads, which sleep. Waking them adds ~10 us to
# the start of a parallel region, once per kernel call: alone, no loss was measurable.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from dem.clump import ClumpTemplate
from dem.factory import BoxRegion, CylinderRegion, Factory
from dem.materials import (
    ContactModel,
    Interaction,
    Material,
    effective_shear,
    effective_youngs,
    rayleigh_time_step,
)
from dem.restitution import beta_edem, beta_exact, rebound_coefficient
from dem.simulation import DemError, DemWarning, Simulation, load_state
from dem.walls import CylinderShell, LinearMotion, Plane, Plate

__all__ = [
    "Material", "Interaction", "ContactModel", "Simulation", "ClumpTemplate", "Factory",
    "BoxRegion", "CylinderRegion", "Plane", "Plate", "CylinderShell", "LinearMotion",
    "DemError", "DemWarning", "load_state", "rayleigh_time_step", "effective_youngs",
    "effective_shear", "beta_edem", "beta_exact", "rebound_coefficient",
]
