"""Ahead-of-time build of the numba kernels into one C extension, ``drivenvh.solvers._aot``.

Why: even with a warm on-disk cache a numba kernel costs ~0.5-0.8 s per process (``import
numba`` plus the compiler-context initialisation at the first call, which imports
``scipy.linalg``).  The extension built here imports in about a millisecond and needs no numba
at run time.  ``numba.pycc`` is deprecated, so this uses only public, supported APIs:

1. every exported kernel (:data:`EXPORTS`: module, function, argument types) gets a
   ``numba.cfunc`` wrapper taking a data pointer plus the shape of every array
   (``numba.carray`` rebuilds the arrays inside);
2. the wrapper's optimised LLVM IR (``cfunc.inspect_llvm()``, the kernel and everything it
   calls linked in) is compiled to a native object file by ``llvmlite`` (every symbol except the
   entry point is made module-internal, so the kernels can share one shared library);
3. a small generated C file exposes each entry point to Python: it reads the arguments through
   the buffer protocol (dtype, dimension and C-contiguity checked) and calls it;
4. setuptools compiles and links C file and objects (``setup.py``: ``build_ext``), so
   ``pip install .``, ``pip install -e .`` and ``make install`` all build it.

The kernels are the very same Python functions the JIT path compiles, so AOT and JIT cannot
drift apart; the extension carries a hash of the kernel sources and is used only while it
matches them (:mod:`drivenvh.solvers.compiled`).

The numba exception and reference-counting helpers the wrapper's IR declares are defined in the
C file as traps: the kernels are compiled with ``error_model="numpy"`` and ``_nrt=False`` and raise
nothing, and arrays built by ``carray`` own no memory, so those paths are unreachable; if one
were reached, the process aborts with a message naming ``DRIVENVH_KERNEL=jit``.

Build by hand (a C compiler is needed)::

    .venv/bin/python -m drivenvh.solvers.build_aot      # writes drivenvh/solvers/_aot*.so

``DRIVENVH_AOT_CPU`` selects the target CPU: ``host`` (default, the build machine's CPU and
features, as numba's JIT does) or an LLVM CPU name such as ``x86-64-v3`` for a portable wheel.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import sysconfig
import tempfile
import time
from pathlib import Path

from drivenvh.solvers.compiled import EXPORTS, MODULE, parse_type, source_hash

HERE = Path(__file__).resolve().parent

SCALAR_LOOPS = frozenset({"rattle"})
"""Kernels compiled without LLVM's loop vectorizer (``NUMBA_LOOP_VECTORIZE=0``, in a subprocess with a
fresh numba cache, so that no vectorized cache entry is linked in).  The rattle kernel's loops run over a
network's few bodies and states, and a vectorized loop there reads as one vector what the loop before
wrote element by element (a mesh force added to its two bodies), which the store-to-load forwarding of
the CPU cannot serve: R2 (four bodies) took 1.27x the CPU time vectorized, R1 1.04x, with bit-identical
results (vectorizing elementwise loops reorders no arithmetic).  The JIT fallback keeps numba's default."""

WIDE_VECTORS = frozenset({"rattle_pair_lanes"})
"""Kernels whose loops LLVM vectorizes at the CPU's full vector width when it has AVX-512 (the host
CPU's features with ``-prefer-256-bit``, in a subprocess with a fresh numba cache, and the object emitted
for the same features).  LLVM's tuning for Intel's AVX-512 server cores vectorizes at 256 bits by
default; the exact lane kernel's packed pass over its 16 lanes (:mod:`drivenvh.solvers._pwl_pair_packed`)
then takes two 512-bit operations per row instead of four 256-bit ones: 0.81x the CPU time on the
kernel runs of the whole S1 sweep (JIT, same process kind), with every field of all 1577 runs bit for
bit the same (elementwise loops vectorized at any width perform the same operations on each element).
Without AVX-512, or with ``DRIVENVH_AOT_CPU`` set, these kernels are built like the others."""

_C_TYPES = {"float64": "double", "int64": "long long"}
_TRAP_PREFIXES = ("numba_", "NRT_")
_UNREACHABLE = {"numba_gil_ensure", "numba_gil_release", "numba_do_raise", "numba_unpickle",
                "numba_runtime_build_excinfo_struct", "NRT_Free", "NRT_MemInfo_call_dtor"}
"""numba runtime helpers the cfunc wrapper declares only for exception and deallocation paths that
kernels compiled with ``error_model="numpy"``, ``_nrt=False`` and ``carray`` arguments never take;
they are defined as traps.  Any other numba helper fails the build (the kernel must avoid it, e.g.
``reshape`` needs ``numba_attempt_nocopy_reshape``), so the JIT fallback is used instead."""


def _wrapper_source(name: str, arg_types: list[str], returns: str | None) -> tuple[str, list[str]]:
    """Python source of the cfunc wrapper and its flat C parameter list (pointer, shape..., scalar)."""
    params, call, c_params = [], [], []
    for i, spec in enumerate(arg_types):
        dtype, ndim = parse_type(spec)
        if ndim == 0:
            params.append(f"a{i}")
            call.append(f"a{i}")
            c_params.append(dtype)
        else:
            dims = [f"s{i}_{d}" for d in range(ndim)]
            params += [f"p{i}", *dims]
            call.append(f"carray(p{i}, ({', '.join(dims)},))")
            c_params += [f"*{dtype}"] + ["int64"] * ndim
    ret = "return " if returns else ""
    src = f"def _aot_{name}({', '.join(params)}):\n    {ret}_target({', '.join(call)})\n"
    return src, c_params


def _cfunc(name: str, func, arg_types: list[str], returns: str | None):
    from numba import carray, cfunc, types

    src, c_params = _wrapper_source(name, arg_types, returns)
    nb_types = [types.CPointer(getattr(types, p[1:])) if p.startswith("*") else getattr(types, p)
                for p in c_params]
    sig = (getattr(types, returns) if returns else types.void)(*nb_types)
    namespace = {"carray": carray, "_target": func}
    exec(src, namespace)  # noqa: S102 - generated from EXPORTS, no user input
    return cfunc(sig)(namespace[f"_aot_{name}"]), c_params


def _object(ir: str, entry: str, symbol: str, target_machine) -> bytes:
    import llvmlite.binding as llvm

    mod = llvm.parse_assembly(ir)
    for fn in mod.functions:
        if fn.is_declaration:
            continue
        if fn.name == entry:
            fn.name = symbol
        else:
            fn.linkage = "internal"
    for gv in mod.global_variables:
        if not gv.is_declaration:
            gv.linkage = "internal"
    mod.verify()
    return target_machine.emit_object(mod)


def _cpu() -> tuple[str, str]:
    """The CPU name and feature string the objects are built for (the host's unless ``DRIVENVH_AOT_CPU``)."""
    import llvmlite.binding as llvm

    llvm.initialize_native_target()
    llvm.initialize_native_asmprinter()
    cpu = os.environ.get("DRIVENVH_AOT_CPU", "host")
    if cpu == "host":
        return llvm.get_host_cpu_name(), llvm.get_host_cpu_features().flatten()
    return cpu, ""


def _wide_features() -> str | None:
    """The host's features with full-width vectorization (:data:`WIDE_VECTORS`), or None without AVX-512."""
    if os.environ.get("DRIVENVH_AOT_CPU", "host") != "host":
        return None
    _, features = _cpu()
    return f"{features},-prefer-256-bit" if "+avx512f" in features.split(",") else None


def _target_machine(features: str | None = None):
    import llvmlite.binding as llvm

    name, host_features = _cpu()
    return llvm.Target.from_default_triple().create_target_machine(
        cpu=name, features=host_features if features is None else features, opt=3, reloc="pic",
        codemodel="default")


def _c_source(entries: list[tuple[str, list[str], list[str], str | None, str]], digest: int,
              traps: list[str]) -> str:
    """C file of the extension: one Python function per kernel plus ``source_hash()``."""
    out = [
        "/* generated by drivenvh/solvers/build_aot.py: do not edit */",
        "#define PY_SSIZE_T_CLEAN", "#include <Python.h>", "#include <stdio.h>", "#include <stdlib.h>", "",
        "static void drivenvh_trap(const char *what) {",
        '    fprintf(stderr, "drivenvh: AOT kernel reached unreachable numba helper %s; '
        'rerun with DRIVENVH_KERNEL=jit\\n", what);',
        "    abort();", "}",
    ]
    for t in traps:
        out.append(f'void *{t}(void) {{ drivenvh_trap("{t}"); return NULL; }}')
    out += [
        "",
        "static int get_array(PyObject *obj, Py_buffer *view, int ndim, char kind, int pos, const char *fn) {",
        "    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) return -1;",
        "    const char *f = view->format ? view->format : \"B\";",
        "    while (*f == '<' || *f == '=' || *f == '@' || *f == '!') f++;",
        "    int ok_kind = kind == 'd' ? (f[0] == 'd' && f[1] == 0)",
        "                               : ((f[0] == 'q' || f[0] == 'l') && f[1] == 0 && view->itemsize == 8);",
        "    if (!ok_kind || view->ndim != ndim || view->itemsize != 8) {",
        "        PyErr_Format(PyExc_TypeError, \"%s: argument %d must be a C-contiguous %d-d %s array, \"",
        "                     \"got format %s ndim %d\", fn, pos, ndim, kind == 'd' ? \"float64\" : \"int64\",",
        "                     view->format ? view->format : \"?\", view->ndim);",
        "        PyBuffer_Release(view);",
        "        return -1;",
        "    }",
        "    return 0;",
        "}", "",
    ]
    methods = []
    for name, arg_types, c_params, returns, symbol in entries:
        proto = ", ".join((_C_TYPES[p[1:]] + " *") if p.startswith("*") else _C_TYPES[p] for p in c_params)
        ret_c = _C_TYPES[returns] if returns else "void"
        out.append(f"extern {ret_c} {symbol}({proto});")
        n = len(arg_types)
        out += [
            f"static PyObject *py_{name}(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {{",
            f"    if (nargs != {n}) {{",
            f'        PyErr_Format(PyExc_TypeError, "{name}() takes {n} arguments, got %zd", nargs);',
            "        return NULL;", "    }",
            f"    Py_buffer views[{max(n, 1)}];", "    int nview = 0;", "    PyObject *result = NULL;",
        ]
        if returns:
            out.append(f"    {ret_c} r = 0;")   # outside the ALLOW_THREADS block, which opens a scope
        call = []
        for i, spec in enumerate(arg_types):
            dtype, ndim = parse_type(spec)
            if ndim == 0:
                if dtype == "float64":
                    out.append(f"    double a{i} = PyFloat_AsDouble(args[{i}]);")
                else:
                    out.append(f"    long long a{i} = PyLong_AsLongLong(args[{i}]);")
                out.append(f"    if (a{i} == -1 && PyErr_Occurred()) {{")
                out.append(f'        PyErr_Format(PyExc_TypeError, "{name}: argument {i} must be a {dtype} scalar");')
                out.append("        goto done;")
                out.append("    }")
                call.append(f"a{i}")
            else:
                kind = "d" if dtype == "float64" else "q"
                check = f"get_array(args[{i}], &views[nview], {ndim}, '{kind}', {i}, \"{name}\")"
                out.append(f"    if ({check}) goto done;")
                out.append(f"    Py_buffer *v{i} = &views[nview++];")
                call.append(f"({_C_TYPES[dtype]} *)v{i}->buf")
                call += [f"(long long)v{i}->shape[{d}]" for d in range(ndim)]
        out.append("    Py_BEGIN_ALLOW_THREADS")
        if returns:
            out.append(f"    r = {symbol}({', '.join(call)});")
        else:
            out.append(f"    {symbol}({', '.join(call)});")
        out.append("    Py_END_ALLOW_THREADS")
        if returns == "float64":
            out.append("    result = PyFloat_FromDouble(r);")
        elif returns == "int64":
            out.append("    result = PyLong_FromLongLong(r);")
        else:
            out.append("    result = Py_NewRef(Py_None);")
        out += ["done:", "    for (int i = 0; i < nview; i++) PyBuffer_Release(&views[i]);", "    return result;",
                "}", ""]
        methods.append(f'    {{"{name}", (PyCFunction)(void (*)(void))py_{name}, METH_FASTCALL, "AOT kernel {name}"}},')
    out += [
        "static PyObject *py_source_hash(PyObject *self, PyObject *unused) {",
        f"    return PyLong_FromLongLong({digest}LL);", "}", "",
        "static PyMethodDef methods[] = {",
        *methods,
        '    {"source_hash", py_source_hash, METH_NOARGS, "hash of the kernel sources this was built from"},',
        "    {NULL, NULL, 0, NULL}", "};", "",
        f'static struct PyModuleDef moddef = {{PyModuleDef_HEAD_INIT, "{MODULE}", '
        '"drivenvh AOT kernels (generated)", -1, methods};',
        f"PyMODINIT_FUNC PyInit_{MODULE}(void) {{ return PyModule_Create(&moddef); }}", "",
    ]
    return "\n".join(out)


def generate(build_dir: Path, jobs: int | None = None) -> tuple[Path, list[Path]]:
    """Compile every kernel of :data:`EXPORTS` to objects and write the C file; return their paths.

    The kernels built in subprocesses (:data:`SCALAR_LOOPS`, :data:`WIDE_VECTORS`) do not depend on the
    others and compile while this process compiles the rest (:func:`_compile_concurrently`); every
    object is the same, byte for byte, whatever ``jobs`` is.

    Parameters
    ----------
    build_dir : Path
        Scratch folder for the generated C file and the object files.
    jobs : int, optional
        Compiler processes running at once, this one included (default: ``DRIVENVH_AOT_JOBS``, else
        the number of usable cores; 1 compiles one kernel after the other). [-]

    Returns
    -------
    tuple
        Path of the C file, list of object-file paths.
    """
    build_dir.mkdir(parents=True, exist_ok=True)
    tm = _target_machine()
    wide = _wide_features()
    tm_wide = _target_machine(wide) if wide is not None else tm
    settings: dict[str, dict[str, str]] = {}
    for name in EXPORTS:
        if name in SCALAR_LOOPS:
            settings[name] = {"NUMBA_LOOP_VECTORIZE": "0"}
        elif name in WIDE_VECTORS and wide is not None:
            settings[name] = {"NUMBA_CPU_NAME": _cpu()[0], "NUMBA_CPU_FEATURES": wide}
    c_params_of: dict[str, list[str]] = {}
    traps: set[str] = set()

    def emit(name: str, ir: str, native_name: str, c_params: list[str]) -> None:
        helpers = {s for s in _symbols_declared(ir) if s.startswith(_TRAP_PREFIXES)}
        if helpers - _UNREACHABLE:
            raise RuntimeError(f"kernel {name} calls numba runtime helpers {sorted(helpers - _UNREACHABLE)}, "
                               "which the extension cannot provide; avoid them in the kernel")
        traps.update(helpers)
        obj = _object(ir, native_name, f"drivenvh_aot_{name}", tm_wide if name in WIDE_VECTORS else tm)
        (build_dir / f"{name}.o").write_bytes(obj)
        c_params_of[name] = c_params

    _compile_concurrently([name for name in EXPORTS if name not in settings], settings, emit, build_dir,
                          _jobs() if jobs is None else jobs)
    entries = [(name, arg_types, c_params_of[name], returns, f"drivenvh_aot_{name}")
               for name, (_, _, arg_types, returns) in EXPORTS.items()]
    c_file = build_dir / f"{MODULE}.c"
    c_file.write_text(_c_source(entries, source_hash(), sorted(traps)))
    return c_file, [build_dir / f"{name}.o" for name in EXPORTS]


def _jobs() -> int:
    """Compiler processes the build runs at once: ``DRIVENVH_AOT_JOBS``, else the usable cores. [-]"""
    value = os.environ.get("DRIVENVH_AOT_JOBS", "").strip()
    if value:
        return max(1, int(value))
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _compile_concurrently(local: list[str], settings: dict[str, dict[str, str]], emit, build_dir: Path,
                          jobs: int) -> None:
    """Compile the kernels of ``local`` one after the other in this process while those of ``settings``
    compile in subprocesses (:func:`_start_ir`), at most ``jobs`` processes at once, and ``emit`` each.

    This process compiles its kernels in the same order whatever ``jobs`` is, and every subprocess kernel
    gets a fresh process and numba cache, so no kernel's IR, and so no object, depends on ``jobs`` or on
    which process finishes first.  A failed subprocess raises ``CalledProcessError``; the others are
    stopped first.

    Parameters
    ----------
    local : list of str
        Kernels compiled in this process, in this order. [-]
    settings : dict
        Kernel name -> numba environment variables of its subprocess. [-]
    emit : callable
        Called with (name, IR, entry-point name, C parameters) as each kernel's IR is ready. [-]
    build_dir : Path
        Scratch folder of the subprocesses' IR files.
    jobs : int
        Processes compiling at once, this one included; 1 runs everything one after the other. [-]
    """
    queue: list[str] = list(settings)
    running: list[tuple] = []

    def start(slots: int) -> None:
        while queue and len(running) < slots:
            name = queue.pop(0)
            running.append(_start_ir(name, build_dir, settings[name]))

    def reap() -> None:
        for job in [job for job in running if job[1].poll() is not None]:
            running.remove(job)
            emit(job[0], *_finish_ir(job))

    try:
        for name in local:
            start(jobs - 1)
            emit(name, *_kernel_ir(name))
            reap()
        while queue or running:
            start(jobs)
            while all(job[1].poll() is None for job in running):
                time.sleep(0.05)
            reap()
    finally:
        for job in running:
            job[1].kill()
            job[1].wait()
            job[2].cleanup()


def _kernel_ir(name: str) -> tuple[str, str, list[str]]:
    """Optimised LLVM IR, entry-point name and C parameters of kernel ``name``'s cfunc wrapper."""
    import importlib

    module, func_name, arg_types, returns = EXPORTS[name]
    cf, c_params = _cfunc(name, getattr(importlib.import_module(module), func_name), arg_types, returns)
    return cf.inspect_llvm(), cf.native_name, c_params


def _start_ir(name: str, build_dir: Path, settings: dict[str, str]) -> tuple:
    """Start :func:`_kernel_ir` of kernel ``name`` in a subprocess with the numba ``settings`` (environment
    variables) and a fresh numba cache: without loop vectorization (:data:`SCALAR_LOOPS`) or at full width
    (:data:`WIDE_VECTORS`).  Returns (name, process, cache folder, IR file, command) for :func:`_finish_ir`."""
    out = build_dir / f"{name}.json"
    cache = tempfile.TemporaryDirectory(prefix="drivenvh-numba-")
    env = {**os.environ, **settings, "NUMBA_CACHE_DIR": cache.name,
           "PYTHONPATH": os.pathsep.join([str(HERE.parent.parent), os.environ.get("PYTHONPATH", "")])}
    cmd = [sys.executable, "-m", "drivenvh.solvers.build_aot", "--ir", name, str(out)]
    return name, subprocess.Popen(cmd, env=env), cache, out, cmd


def _finish_ir(job: tuple) -> tuple[str, str, list[str]]:
    """Wait for a subprocess of :func:`_start_ir`; its kernel's IR, entry-point name and C parameters."""
    _, process, cache, out, cmd = job
    try:
        if process.wait() != 0:
            raise subprocess.CalledProcessError(process.returncode, cmd)
    finally:
        cache.cleanup()
    ir, native_name, c_params = json.loads(out.read_text(encoding="utf-8"))
    return ir, native_name, c_params


def build(output_dir: Path | None = None) -> Path:
    """Build the extension without setuptools (``cc -shared``); return the written file.

    Parameters
    ----------
    output_dir : Path, optional
        Destination folder (default: the ``drivenvh/solvers`` package folder).
    """
    out_dir = Path(output_dir or HERE)
    with tempfile.TemporaryDirectory() as tmp:
        c_file, objects = generate(Path(tmp))
        target = out_dir / (MODULE + sysconfig.get_config_var("EXT_SUFFIX"))
        cc = os.environ.get("CC", sysconfig.get_config_var("CC") or "cc").split()
        cmd = [*cc, "-shared", "-fPIC", "-O2", f"-I{sysconfig.get_paths()['include']}", str(c_file),
               *map(str, objects), "-lm", "-o", str(target)]
        subprocess.run(cmd, check=True)
    return target


def _symbols_declared(ir: str) -> list[str]:
    """External functions an IR module declares (for diagnostics). [-]"""
    return sorted(set(re.findall(r'^declare [^@]*@"?([\w.$]+)"?\(', ir, re.M)))


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "--ir":   # one kernel's IR for _subprocess_ir (internal)
        Path(sys.argv[3]).write_text(json.dumps(_kernel_ir(sys.argv[2])), encoding="utf-8")
    else:
        print(f"built {build(Path(sys.argv[1]) if len(sys.argv) > 1 else None)}")
