"""C code generation and compilation of the symbolic equations.

Why C through gcc and ctypes rather than numba or lambdify (``docs/performance.md``):
a cse'd C kernel for all six matrices is one
call of a few µs from Python, its build is one gcc run, a warm start is a
``dlopen`` of a cached ``.so`` (milliseconds, where numba recompiles or reloads
its own cache per function), and it needs no dependency beyond the C compiler that
pip already requires on this machine.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from pathlib import Path
from typing import Sequence

import sympy as sp
from sympy.printing.c import C99CodePrinter

from ..model.functions import C_FORMS

# -ffp-contract=off: no fused multiply-adds, so that a step rounds alike on every processor
CFLAGS = ["-O2", "-fPIC", "-shared", "-pthread", "-fno-math-errno", "-ffp-contract=off", "-w"]


class _Printer(C99CodePrinter):
    """C99 printer with small integer powers as products (pow(x, 2) costs a libm call at
    -O0) and zeroth powers as 1. Half-integer powers stay libm's pow: a sqrt and products
    would round differently, and the recorded trajectories are kept bit for bit."""

    def _print_Pow(self, expr: sp.Pow) -> str:
        b, e = expr.as_base_exp()
        if e.is_Integer and 1 < abs(int(e)) <= 4:
            base = self.parenthesize(b, 100)
            prod = "*".join([f"({base})"] * abs(int(e)))
            return f"({prod})" if e > 0 else f"(1.0/({prod}))"
        if e.is_zero:  # x**0.0 (a Float exponent sympy keeps): libm's pow returns exactly 1
            return "1.0"
        return super()._print_Pow(expr)

    def _print_Function(self, expr: sp.Function) -> str:
        """The element functions of :mod:`amputee_gym.model.functions` in their C forms."""
        form = C_FORMS.get(type(expr).__name__)
        if form is not None:
            return form([self._print(a) for a in expr.args])
        return super()._print_Function(expr)


def c_function(name: str, args: Sequence[tuple[str, Sequence[sp.Symbol]]], outputs: Sequence[sp.Expr],
               write_zeros: bool = True) -> str:
    """One C function ``void name(const double *arg…, double *out)`` with cse.

    With ``write_zeros=False`` the structurally zero outputs are not written: the
    caller zeroes ``out`` once (the full formulation's matrices are mostly zeros)."""
    printer = _Printer()
    sig = ", ".join([f"const double *{a}" for a, _ in args] + ["double *out"])
    lines = [f"void {name}({sig}) {{"]
    for a, syms in args:
        for i, s in enumerate(syms):
            lines.append(f"  const double {s.name} = {a}[{i}];")
    outputs = [sp.sympify(o) for o in outputs]
    tmp, reduced = sp.cse(outputs, symbols=sp.numbered_symbols("t_"), optimizations=None)
    for s, e in tmp:
        lines.append(f"  const double {s.name} = {printer.doprint(e)};")
    for i, e in enumerate(reduced):
        if e != 0:
            lines.append(f"  out[{i}] = {printer.doprint(e)};")
        elif write_zeros:
            lines.append(f"  out[{i}] = 0.0;")
    lines.append("}")
    return "\n".join(lines) + "\n"


def sparsity_pattern(name: str, entries: Sequence[sp.Expr], n_cols: int) -> str:
    """C definitions of the structurally nonzero entries of a row-major matrix:
    ``NNZ_name`` and ``name_R``, ``name_C`` (row and column of each)."""
    idx = [i for i, e in enumerate(entries) if sp.sympify(e) != 0]
    rows = ", ".join(str(i // n_cols) for i in idx) or "0"
    cols = ", ".join(str(i % n_cols) for i in idx) or "0"
    size = max(len(idx), 1)
    return (f"#define NNZ_{name} {len(idx)}\n"
            f"static const int {name}_R[{size}] = {{{rows}}};\n"
            f"static const int {name}_C[{size}] = {{{cols}}};\n")


def compile_shared(source: str, workdir: Path, stem: str = "kernels") -> Path:
    """Compile C source into ``workdir/stem.so`` and return its path."""
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        raise RuntimeError(
            f"the C compiler {cc!r} is not on PATH; amputee_gym compiles its equations with it "
            "(install gcc, or set CC to a C compiler)"
        )
    c_path = workdir / f"{stem}.c"
    so_path = workdir / f"{stem}.so"
    c_path.write_text("#include <math.h>\n\n" + source)
    res = subprocess.run([cc, *CFLAGS, "-o", str(so_path), str(c_path), "-lm"], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"compiling {c_path} failed:\n{res.stderr[-4000:]}")
    return so_path


def load_functions(so_path: Path, names: Sequence[str], n_args: dict[str, int]) -> dict[str, ctypes._CFuncPtr]:
    """Load the named kernels; each takes ``n_args`` const double pointers and an out pointer.

    They are loaded as a ``PyDLL``: a call keeps the GIL, which for calls of a few
    microseconds costs less than releasing it and taking it back (a contended hand-over
    is a system call). ``"_lib"`` is that handle, ``"_lib_nogil"`` a ``CDLL`` of the same
    library for the long calls that other threads may overlap."""
    lib = ctypes.PyDLL(str(so_path))
    out = {}
    for nm in names:
        fn = getattr(lib, nm)
        fn.argtypes = [ctypes.c_void_p] * (n_args[nm] + 1)
        fn.restype = None
        out[nm] = fn
    out["_lib"] = lib  # keep the library alive
    out["_lib_nogil"] = ctypes.CDLL(str(so_path))
    return out
