"""Software prefetch for compiled kernels: ask for the cache lines of a pixel's disparity vector
before the kernel reads them.

A kernel that walks a (H, W, D) volume down a column moves a whole row's bytes (W D itemsize)
from one pixel to the next: no hardware prefetcher follows a stride past a page, so every pixel
waits on memory for its C, L and S vectors. Asking for them a few pixels ahead
(:func:`prefetch_cells`) overlaps those waits with the work on the pixels between: MGM's two
column-line diagonal directions 42.6 -> 26.5 ms and 32.8 -> 18.9 ms a direction on a
Motorcycle-sized volume (500 x 741 x 70, uint16), the row-walking directions unchanged
(docs/benchmarks.md). A prefetch is only a hint: it never changes a value.
"""

from __future__ import annotations

import numba
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

#: Bytes of a cache line (x86-64 and most ARM cores).
LINE = 64


@intrinsic
def prefetch(typingctx, a, i, j, k):
    """Hint the cache line that holds ``a[i, j, k]`` (a 3-D array, indices inside it) into every
    cache level for a read (LLVM's ``llvm.prefetch``: read, locality 3, data)."""
    if not (isinstance(a, types.Array) and a.ndim == 3 and all(isinstance(t, types.Integer) for t in (i, j, k))):
        return None
    sig = types.void(a, i, j, k)

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        inds = [context.cast(builder, v, t, types.intp) for v, t in zip(args[1:], signature.args[1:])]
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, inds, wraparound=False)
        byte = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [byte, i32, i32, i32]),
                                            "llvm.prefetch.p0")  # fmt: skip
        builder.call(fn, [builder.bitcast(ptr, byte), ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return sig, codegen


@numba.njit(cache=True, inline="always")
def prefetch_cells(a, i, j):  # pragma: no cover - compiled
    """Hint every cache line of ``a[i, j, :]`` (a C-contiguous 3-D array): one element a line
    and the last one, which a vector that does not start on a line's boundary reaches into."""
    n = a.shape[2]
    step = max(1, LINE // a.itemsize)
    for k in range(0, n, step):
        prefetch(a, i, j, k)
    prefetch(a, i, j, n - 1)
