"""Compiled kernels over blocks of vehicles, and running them on the cores.

A block kernel takes the range of blocks it is to fly, (first, stop), ahead of its own
arguments, and loops over them; `run_blocks` hands the blocks to numba.get_num_threads()
threads a few at a time (a thread held up by other work on a shared machine then takes fewer),
each call releasing the GIL. The blocks are independent, so the figures do not depend on
which thread flies which.

Why not numba's prange: its parallel lowering costs 2-3 s of compilation a kernel on a cold
cache (measured on the trajectory and 6-DOF kernels, against the same loop run on threads),
most of a first run's wait; what it gave besides the threads is the `noalias` marking of the
arguments, which `block_kernel` asks for directly. That is a promise the callers keep: no
array argument of a block kernel overlaps another that the kernel writes (each written array
is an allocation of its own). Without it LLVM vectorises no loop that gathers from a table.
"""

from __future__ import annotations

import functools
import threading
from concurrent.futures import ThreadPoolExecutor

import numba
from numba import njit
from numba.core.compiler import Compiler

PIECES_PER_THREAD = 32  # blocks are handed out in this many pieces per thread: the last ends at most a piece later

# The helpers compiled into the kernels. `inlined`: by LLVM (forceinline), each compiled once
# per signature, with no wrapper for Python (only compiled code calls them) and no licence with
# floating point, so that every kernel that calls one has its values to the bit.
inlined = njit(cache=True, error_model="numpy", forceinline=True, no_cpython_wrapper=True)
# `ir_inlined`: by numba itself, for the small helpers called with a constant row or
# coefficient (numba types a constant argument as its literal value, so a forceinline helper
# is compiled once for every constant it is called with, tens of times a kernel), and for code
# that must see the block's fixed row length where it is inlined (the 6-DOF's derivative).
ir_inlined = njit(cache=True, error_model="numpy", inline="always")


class _NoAliasCompiler(Compiler):
    """numba's compiler with the kernel's array arguments marked noalias (see the module)."""

    def __init__(self, typingctx, targetctx, library, args, return_type, flags, locals):
        flags = flags.copy()
        flags.noalias = True
        super().__init__(typingctx, targetctx, library, args, return_type, flags, locals)


def block_kernel(function=None, **options):
    """njit a block kernel (cached, GIL released, error_model numpy, arguments noalias);
    `options` are further njit options, e.g. fastmath. As @block_kernel or @block_kernel(...)."""
    jit = njit(cache=True, nogil=True, error_model="numpy", pipeline_class=_NoAliasCompiler, **options)
    return jit if function is None else jit(function)


def run_blocks(kernel, n_blocks: int, *args) -> None:
    """kernel(first, stop, *args) over blocks 0 .. n_blocks - 1, on the threads: this one and
    numba.get_num_threads() - 1 of a pool kept for the process, each taking the next piece."""
    threads = min(numba.get_num_threads(), n_blocks)
    if threads <= 1:
        kernel(0, n_blocks, *args)
        return
    pieces = min(n_blocks, PIECES_PER_THREAD * threads)
    edges = [n_blocks * i // pieces for i in range(pieces + 1)]
    todo, lock = iter(zip(edges[:-1], edges[1:])), threading.Lock()

    def fly() -> None:
        while True:
            with lock:
                piece = next(todo, None)
            if piece is None:
                return
            kernel(*piece, *args)

    helpers = [_pool().submit(fly) for _ in range(threads - 1)]
    fly()
    for helper in helpers:
        helper.result()


@functools.cache
def _pool() -> ThreadPoolExecutor:
    """The threads that fly blocks beside the caller's, as many as numba may use."""
    return ThreadPoolExecutor(max(numba.config.NUMBA_NUM_THREADS - 1, 1), thread_name_prefix="tolerance-blocks")
