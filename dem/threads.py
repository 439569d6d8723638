"""Barriers for one parallel region that lasts a whole run of steps.

Starting and joining a ``prange`` loop costs 1.5-3 us on two threads of a shared VM, a spin
barrier here 0.2-0.45 us (``benchmarks/bench_barrier.py``). The engine therefore opens one
region per call, with one block of work per thread, and separates the phases of a step with
:func:`barrier`, as LAMMPS' and Kokkos' thread teams do.

A barrier only works if every block runs at the same time on its own thread. OpenMP's team
does that; other threading layers or an OpenMP runtime that grants fewer threads might run
two blocks one after the other on one thread. :func:`handshake` finds that out at the start
of a region, without a deadlock: the blocks either all meet or all give up
(``handshake`` returns False), and the caller runs again on one block.

``sync`` is an int64 array of zeros (one cache line per counter, then the caller's entries),
made by :func:`new_sync` and reset by the caller before each region.
"""

from __future__ import annotations

import ctypes
import platform
import sys

import numpy as np
from llvmlite import binding as llvm
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

# counters, one per 64-byte line: the arrivals at barriers, the barriers passed, the
# handshake's arrivals and its outcome; from SYNC_USER on, the caller's own entries
SYNC_ARRIVED, SYNC_PASSED, SYNC_MET, SYNC_STATE, SYNC_USER = 0, 8, 16, 24, 32
STATE_WAIT, STATE_GO, STATE_ALONE = 0, 1, 2
# spins before a waiting thread starts to yield its core (a few microseconds), and yields
# before a handshake gives up (about a second when nobody else wants the core)
_SPINS_BEFORE_YIELD = 4000
_YIELDS_BEFORE_GIVING_UP = 1_000_000


def _register_yield():
    """Make the OS's "yield this core" call known to the JIT as ``dem_yield`` (sched_yield,
    or SwitchToThread on Windows), so that cached machine code links to it by that name."""
    if sys.platform == "win32":
        fn = ctypes.windll.kernel32.SwitchToThread
    else:
        fn = ctypes.CDLL(None).sched_yield
    llvm.add_symbol("dem_yield", ctypes.cast(fn, ctypes.c_void_p).value)


_register_yield()
_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686", "x86")


def _slot_pointer(context, builder, aryty, ary, idx):
    return cgutils.get_item_pointer(context, builder, aryty,
                                    context.make_array(aryty)(context, builder, ary), [idx])


@intrinsic
def atomic_add(typingctx, arr, idx, val):
    """``arr[idx] += val`` as one sequentially consistent atomic step; returns the old value."""
    def codegen(context, builder, sig, args):
        ptr = _slot_pointer(context, builder, sig.args[0], args[0], args[1])
        return builder.atomic_rmw("add", ptr, args[2], "seq_cst")
    return types.int64(arr, idx, types.int64), codegen


@intrinsic
def atomic_load(typingctx, arr, idx):
    """``arr[idx]`` read with acquire order: what was written before the matching release is
    visible after it."""
    def codegen(context, builder, sig, args):
        ptr = _slot_pointer(context, builder, sig.args[0], args[0], args[1])
        return builder.load_atomic(ptr, "acquire", 8)
    return types.int64(arr, idx), codegen


@intrinsic
def compare_exchange(typingctx, arr, idx, expected, new):
    """Set ``arr[idx] = new`` if it equals ``expected``, atomically; True if it did."""
    def codegen(context, builder, sig, args):
        ptr = _slot_pointer(context, builder, sig.args[0], args[0], args[1])
        res = builder.cmpxchg(ptr, args[2], args[3], "seq_cst", "seq_cst")
        return builder.extract_value(res, 1)
    return types.boolean(arr, idx, types.int64, types.int64), codegen


@intrinsic
def _relax(typingctx):
    """A spin-wait hint (x86 ``pause``); nothing elsewhere."""
    def codegen(context, builder, sig, args):
        if _X86:
            fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), []),
                                                "llvm.x86.sse2.pause")
            builder.call(fn, [])
        return context.get_dummy_value()
    return types.void(), codegen


@intrinsic
def _yield(typingctx):
    """Give the core to another thread (see :func:`_register_yield`)."""
    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(32), []),
                                            "dem_yield")
        builder.call(fn, [])
        return context.get_dummy_value()
    return types.void(), codegen


@njit(cache=True, inline="always")
def _wait(spins):
    if spins < _SPINS_BEFORE_YIELD:
        _relax()
    else:
        _yield()


@njit(cache=True)
def barrier(sync, nblocks, passed):
    """Wait until all ``nblocks`` blocks have called this for the ``passed``-th time (counted
    from 1 in each block). Writes before it in any block are visible after it in all."""
    if atomic_add(sync, SYNC_ARRIVED, 1) + 1 == nblocks * passed:
        atomic_add(sync, SYNC_PASSED, 1)
        return
    spins = 0
    while atomic_load(sync, SYNC_PASSED) < passed:
        _wait(spins)
        spins += 1


@njit(cache=True)
def handshake(sync, nblocks):
    """True when all ``nblocks`` blocks are running at once, False (in every block) when one
    waited about a second for the others in vain: they run one after another."""
    if atomic_add(sync, SYNC_MET, 1) + 1 == nblocks:
        compare_exchange(sync, SYNC_STATE, STATE_WAIT, STATE_GO)
    spins = 0
    while atomic_load(sync, SYNC_STATE) == STATE_WAIT:
        _wait(spins)
        spins += 1
        if spins > _SPINS_BEFORE_YIELD + _YIELDS_BEFORE_GIVING_UP:
            compare_exchange(sync, SYNC_STATE, STATE_WAIT, STATE_ALONE)
    return atomic_load(sync, SYNC_STATE) == STATE_GO


def new_sync(user_entries):
    """A zeroed ``sync`` array whose counters start on 64-byte lines, with ``user_entries``
    more from ``SYNC_USER`` on."""
    size = SYNC_USER + user_entries
    raw = np.zeros(size + 8, np.int64)
    skip = (-raw.ctypes.data % 64) // 8
    return raw[skip:skip + size]
