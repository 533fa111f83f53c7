"""Kernel loading (drivenvh.solvers.compiled): AOT extension against the JIT kernels, fallback note."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from test_solvers import FIRING, OMEGA0, r1

from drivenvh.metrics import rattle as RM
from drivenvh.solvers import compiled, contact_step, simulate, static_state


def test_parse_type_accepts_c_contiguous_only():
    assert compiled.parse_type("float64") == ("float64", 0)
    assert compiled.parse_type("int64[:, ::1]") == ("int64", 2)
    assert compiled.parse_type("float64[:, :, :, ::1]") == ("float64", 4)
    with pytest.raises(ValueError, match="C-contiguous"):
        compiled.parse_type("float64[:, :]")
    with pytest.raises(ValueError, match="float64 or int64"):
        compiled.parse_type("float32[::1]")


def test_solver_imports_are_the_lines_an_anchored_regex_finds():
    """The source-hash scan finds exactly what ``re.findall`` with a line-anchored pattern finds."""
    import re
    from pathlib import Path

    anchored = re.compile(r"^[ \t]*from[ \t]+drivenvh\.solvers\.(\w+)[ \t]+import", re.M)
    texts = [p.read_text(encoding="utf-8") for p in Path(compiled.__file__).parent.glob("*.py")]
    texts += ["from drivenvh.solvers.a import b", "  from drivenvh.solvers.x  import y\nz = 'drivenvh.solvers.q'",
              "x = 1  # from drivenvh.solvers.q import r", "\tfrom  drivenvh.solvers.c\timport d\n",
              "drivenvh.solvers.", "from drivenvh.solvers.a\nimport b",
              "\nfrom drivenvh.solvers._e import f\r\nfrom drivenvh.solvers.g import h"]
    assert sum(bool(anchored.findall(t)) for t in texts) > 5
    for text in texts:
        assert compiled._solver_imports(text) == anchored.findall(text), text


def test_every_export_names_an_existing_numba_kernel():
    import importlib

    for name, (module, func, args, returns) in compiled.EXPORTS.items():
        fn = getattr(importlib.import_module(module), func)
        assert hasattr(fn, "py_func"), name  # a numba dispatcher: the JIT fallback exists
        assert fn.py_func.__code__.co_argcount == len(args), name
        assert returns in (None, "float64", "int64")


def _aot_or_skip():
    try:
        from drivenvh.solvers import _aot
    except ImportError:
        pytest.skip("AOT extension not built (pip install -e . builds it; needs a C compiler)")
    if int(_aot.source_hash()) != compiled.source_hash():
        pytest.skip("AOT extension is stale (kernel sources edited since the build): JIT is used")
    return _aot


def test_aot_rattle_kernel_equals_jit_kernel(monkeypatch):
    _aot_or_skip()
    s = r1()
    y0 = static_state(s, OMEGA0)
    out = {}
    for name in ("aot", "jit"):
        monkeypatch.setenv("DRIVENVH_KERNEL", name)
        compiled.reset()
        assert compiled.backend("rattle") == name
        out[name] = simulate(s, y0, t_end=0.2, t_record=0.05, dt=contact_step(s), output_step=1e-4,
                             cycle_period=FIRING)
    compiled.reset()
    # the same LLVM IR compiled by the same LLVM (numba's JIT and llvmlite's object emitter)
    assert_allclose(out["aot"].final_state, out["jit"].final_state, rtol=1e-13)
    assert_allclose(out["aot"].mesh_force, out["jit"].mesh_force, rtol=0, atol=1e-9)
    assert RM.impacts(out["aot"])[0] == RM.impacts(out["jit"])[0] > 0


def test_aot_pair_exact_kernel_equals_jit_kernel(monkeypatch):
    _aot_or_skip()
    s = r1()
    y0 = static_state(s, OMEGA0)
    out = {}
    for name in ("aot", "jit"):
        monkeypatch.setenv("DRIVENVH_KERNEL", name)
        compiled.reset()
        assert compiled.backend("rattle_pair_exact") == name
        out[name] = simulate(s, y0, t_end=0.2, t_record=0.05, dt=contact_step(s), output_step=1e-4,
                             cycle_period=FIRING, method="pair_exact")
    compiled.reset()
    assert_allclose(out["aot"].final_state, out["jit"].final_state, rtol=1e-13)
    assert_allclose(out["aot"].mesh_force, out["jit"].mesh_force, rtol=0, atol=1e-9)
    assert RM.impacts(out["aot"])[0] == RM.impacts(out["jit"])[0] > 0


def test_aot_star_exact_kernel_equals_jit_kernel(monkeypatch):
    from test_star_exact import _star

    _aot_or_skip()
    s = _star(3)
    y0 = static_state(s, OMEGA0)
    out = {}
    for name in ("aot", "jit"):
        monkeypatch.setenv("DRIVENVH_KERNEL", name)
        compiled.reset()
        assert compiled.backend("rattle_star_exact") == name
        out[name] = simulate(s, y0, t_end=0.1, t_record=0.05, dt=1.9e-5, output_step=1e-4,
                             cycle_period=FIRING, method="star_exact")
    compiled.reset()
    assert_allclose(out["aot"].final_state, out["jit"].final_state, rtol=1e-13)
    assert_allclose(out["aot"].mesh_force, out["jit"].mesh_force, rtol=0, atol=1e-9)
    assert np.array_equal(RM.impacts(out["aot"]), RM.impacts(out["jit"])) and RM.impacts(out["aot"]).sum() > 0


def _star3():
    from test_star_exact import _star

    return _star(3)


def _chain3():
    from test_rk4_chain_run import _chain

    return _chain(3)


@pytest.mark.parametrize(("export", "network"), [("rattle_star_rk4", _star3), ("rattle_chain_rk4", _chain3)])
def test_aot_specialised_rk4_kernel_equals_jit_kernel(monkeypatch, export, network):
    _aot_or_skip()
    s = network()
    y0 = static_state(s, OMEGA0)
    out = {}
    for name in ("aot", "jit"):
        monkeypatch.setenv("DRIVENVH_KERNEL", name)
        compiled.reset()
        assert compiled.backend(export) == name
        out[name] = simulate(s, y0, t_end=0.06, t_record=0.03, dt=contact_step(s), output_step=1e-4,
                             cycle_period=FIRING)
    compiled.reset()
    assert_allclose(out["aot"].final_state, out["jit"].final_state, rtol=1e-13)
    assert_allclose(out["aot"].mesh_force, out["jit"].mesh_force, rtol=0, atol=1e-9)
    assert np.array_equal(RM.impacts(out["aot"]), RM.impacts(out["jit"])) and RM.impacts(out["aot"]).sum() > 0


def test_aot_wrapper_checks_dtype_and_dimensions():
    aot = _aot_or_skip()
    args = [np.zeros(1)] * len(compiled.EXPORTS["rattle"][2])
    with pytest.raises(TypeError, match="argument 3"):
        aot.rattle(*args)  # argument 3 must be an int64 scalar, got an array
    with pytest.raises(TypeError, match="takes"):
        aot.rattle(np.zeros(1))


def test_jit_fallback_announces_a_cold_compile_through_firstrun(monkeypatch):
    from drivenvh.solvers import firstrun

    calls = []

    class Dispatcher:
        def __call__(self, *args):
            return sum(args)

    monkeypatch.setattr(firstrun, "numba_cache_missing", lambda d: True)
    monkeypatch.setattr(firstrun, "_announced", set())
    monkeypatch.setattr(firstrun, "_handler", lambda label, est: _Recorder(calls, label, est))
    monkeypatch.setattr(compiled, "_LOADED", {})
    fn = compiled._announcing("rattle", Dispatcher())
    assert fn(1, 2) == 3 and fn(3, 4) == 7  # the second call goes through the same wrapper once more
    assert calls == [("rattle kernel", compiled.COMPILE_ESTIMATE_S["rattle"])]
    # later kernel() calls skip the compile notice; the rattle kernel still runs through a worker thread
    assert isinstance(compiled._LOADED["rattle"].__wrapped__, Dispatcher)
    monkeypatch.setattr(firstrun, "numba_cache_missing", lambda d: False)
    d = Dispatcher()
    assert compiled._announcing("rattle", d).__wrapped__ is d
    assert compiled._announcing("lti_chain", d) is d           # short kernels are called directly


class _Recorder:
    def __init__(self, calls, label, est):
        calls.append((label, est))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_aot_tipin_kernels_equal_jit_kernels(monkeypatch):
    """The linear-plant kernels (expm, pwl limits, lti loops, cascade, corrections, mode fit, plant arrays, time
    grid) through both backends."""
    _aot_or_skip()
    from drivenvh.solvers import lti, signals, substep
    from drivenvh.solvers.tipin import first_reaching, mode_basis, mode_projection

    rng = np.random.default_rng(7)
    A = rng.normal(size=(4, 4)) - 3.0 * np.eye(4)
    B = rng.normal(size=(4, 2))
    u = np.cumsum(rng.normal(size=400))
    tp, vp = np.array([0.0, 0.1, 0.1, 0.3, 0.5]), np.array([1.0, 1.0, 3.0, 2.0, 2.0])
    t = np.linspace(-0.1, 0.6, 301)
    C, D = rng.normal(size=(5, 4)), rng.normal(size=(5, 2))
    steps, deltas = np.array([3, 3, 50]), rng.normal(size=(3, 4))
    out = {}
    for name in ("aot", "jit"):
        monkeypatch.setenv("DRIVENVH_KERNEL", name)
        compiled.reset()
        assert compiled.backend("lti_expm") == name
        phi, g0, g1 = lti.discretise_foh(A, B, 1e-2)
        fast, slow, req = lti.cascade_outputs(phi, g0, g1, C, D, np.ones(4), u[:-1], u[1:], 1e-2, 3,
                                              np.zeros((2, 2)), np.zeros((2, 1)), np.zeros((2, 1)), np.zeros(2),
                                              1.0, np.zeros(2), -5.0, 5.0, 2, 0.5, corrections=(steps, deltas))
        out[name] = [phi, g0, g1, lti.lti_outputs(phi, g0, g1, C, D, np.ones(4), u[:-1], u[1:], 1e-2),
                     *lti.simulate_chain(u[:-1], u[1:], 1e-2, 0.1, np.ones(4), 2, -5.0, 5.0, True, 0.9, 0.05,
                                         1e-4, 0.3, np.ones(4), 10.0, 0, 0.0, phi[None], g0[None], g1[None],
                                         C[None], D[None], np.ones(4), 0.5),
                     substep.correction_outputs(phi, C, steps, deltas, 80), fast, slow, req,
                     signals.pwl_evaluate(tp, vp, t, "right"), signals.pwl_evaluate(tp, vp, t[::-1], "left"),
                     np.array([first_reaching(u, 0.0, u.max(), 0.9)]),
                     *mode_basis(np.arange(400) * 1e-3, 10, 390, 2, 0.01, complex(-3.0, 40.0), 16),
                     *mode_projection(np.arange(400) * 1e-3, 10, 390, 2, 0.01, complex(-3.0, 40.0), 16, True),
                     *mode_projection(np.arange(400) * 1e-3, 10, 390, 1, 0.01, complex(-3.0, 40.0), 16, False),
                     *lti.discretise_foh_padded(A[:2, :2], B[:2, :1], 1e-2, 3), lti.time_grid(50, 1e-3),
                     *lti.plant_system(np.stack([A, A.T]), np.stack([B, -B]), C[:2, :4], D[:2], C[2:4, :4], D[2:4], 0.05,
                                       1e-2, 1, 3.0, (4, 6))[0]]
    compiled.reset()
    for a, j in zip(out["aot"], out["jit"], strict=True):
        assert_allclose(a, j, rtol=1e-12, atol=1e-12 * max(1.0, float(np.abs(j).max())))


@pytest.mark.parametrize("command, scenario", [("rattle", "bench/r1.yaml"), ("tipin", "bench/t1.yaml")])
def test_commands_run_without_numba_when_the_extension_is_current(command, scenario, tmp_path):
    """With a current AOT extension a whole command never imports numba (the start-up cost it avoids)."""
    import subprocess
    import sys
    from pathlib import Path

    _aot_or_skip()
    root = Path(__file__).resolve().parents[2]
    code = ("import sys\nfrom drivenvh.cli import main\n"
            f"sys.argv = ['drivenvh', {command!r}, {str(root / scenario)!r}, '-q', '-o', {str(tmp_path / 'r.h5')!r}]\n"
            "try:\n    main()\nexcept SystemExit as exc:\n    assert not exc.code, exc.code\n"
            "print('numba' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out[-1] == "False"
