"""Fused multiply-adds on short vectors for the compiled kernels (numba intrinsics).

``vfma2(a, b, c)`` and ``vfma4(a, b, c)`` take tuples of 2 or 4 float64 and return the tuple
``(a[i] * b[i] + c[i])`` with one rounding per element (LLVM's ``llvm.fma`` on a vector): the same
value per element as a scalar fused multiply-add, so a kernel that writes the rows of a small
matrix-vector recursion as columns of these stays bit for bit equal to the row-by-row loop whose
``a * b + c`` the compiler contracts to fused multiply-adds, while the rows share one vector
instruction. Used by :mod:`drivenvh.solvers._cascade_generated`; importing this module imports
numba (the AOT build and the JIT fallback only).
"""

from __future__ import annotations

from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic


def _as_vector(builder, value, n):
    """The LLVM ``<n x double>`` of a numba UniTuple value."""
    vector = ir.Constant(ir.VectorType(ir.DoubleType(), n), ir.Undefined)
    for i in range(n):
        vector = builder.insert_element(vector, builder.extract_value(value, i), ir.Constant(ir.IntType(32), i))
    return vector


def _fma_codegen(n):
    """Code generator of the n-element fused multiply-add (``llvm.fma.v<n>f64``)."""
    def codegen(context, builder, signature, args):
        vt = ir.VectorType(ir.DoubleType(), n)
        name = f"llvm.fma.v{n}f64"
        fn = builder.module.globals.get(name) or ir.Function(builder.module, ir.FunctionType(vt, [vt, vt, vt]), name)
        result = builder.call(fn, [_as_vector(builder, a, n) for a in args])
        out = context.get_value_type(signature.return_type)(ir.Undefined)
        for i in range(n):
            out = builder.insert_value(out, builder.extract_element(result, ir.Constant(ir.IntType(32), i)), i)
        return out
    return codegen


def _typer(n):
    tup = types.UniTuple(types.float64, n)

    def typer(typingctx, a, b, c):
        if all(isinstance(x, types.UniTuple) and x.count == n and x.dtype == types.float64 for x in (a, b, c)):
            return tup(tup, tup, tup), _fma_codegen(n)
        return None
    typer.__name__ = typer.__qualname__ = f"vfma{n}"
    return typer


vfma2 = intrinsic(_typer(2))
"""(a0 b0 + c0, a1 b1 + c1) for 2-tuples of float64, each fused (one rounding). [unit of c]"""
vfma4 = intrinsic(_typer(4))
"""(a_i b_i + c_i) for 4-tuples of float64, each fused (one rounding). [unit of c]"""
