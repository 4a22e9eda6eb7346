"""``view(a, off, shape)``: a C-contiguous view of ``shape`` on the flat memory of the
C-contiguous array ``a``, starting at element ``off``; numba only.

Why not a slice: numba's slice ``R[r0 : r0 + k, :m]`` applies Python's rules at run time
(negative bounds, clipping to the shape) on every axis, about ten instructions and two branches
an axis, and gives an 'A'-layout array whose strides every access then reads.  The right-hand
side makes about thirty views a call; on the RP (n = m = 2) that was ~40 ns of a ~550 ns call.
A view here is the pointer, the shape and strides computed from the shape, nothing else: the
caller guarantees the region ``off .. off + prod(shape)`` lies inside ``a`` (the packing's
layout does, scenarios/compiled/_layout.py).  The view shares ``a``'s memory and owner.
"""

from __future__ import annotations

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic
from numba.np.arrayobj import make_array, populate_array


@intrinsic
def view(typingctx, a, off, shape):
    """The view (module docstring); ``shape`` an int or a tuple of ints."""
    if not isinstance(a, types.Array) or a.layout != "C" or not isinstance(off, types.Integer):
        return None
    dims = list(shape) if isinstance(shape, types.BaseTuple) else [shape]
    if not dims or not all(isinstance(d, types.Integer) for d in dims):
        return None
    ret = types.Array(a.dtype, len(dims), "C")

    def codegen(context, builder, sig, args):
        intp = context.get_value_type(types.intp)
        src = make_array(sig.args[0])(context, builder, args[0])
        out = make_array(ret)(context, builder)
        if isinstance(sig.args[2], types.BaseTuple):
            vals = [builder.extract_value(args[2], k) for k in range(len(dims))]
        else:
            vals = [args[2]]
        sh = [context.cast(builder, v, t, types.intp) for v, t in zip(vals, dims, strict=True)]
        item = context.get_constant(
            types.intp, context.get_abi_sizeof(context.get_data_type(a.dtype))
        )
        strides, acc = [], item
        for s in reversed(sh):
            strides.insert(0, acc)
            acc = builder.mul(acc, s)
        start = context.cast(builder, args[1], sig.args[1], types.intp)
        populate_array(
            out,
            data=builder.gep(src.data, [start]),
            shape=cgutils.pack_array(builder, sh, intp),
            strides=cgutils.pack_array(builder, strides, intp),
            itemsize=item,
            meminfo=src.meminfo,
            parent=src.parent,
        )
        return out._getvalue()

    return ret(a, off, shape), codegen
