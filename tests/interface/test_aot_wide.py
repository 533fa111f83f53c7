"""The AOT build's full-width vectorization of the lane kernels: only with AVX-512 on the host."""

from __future__ import annotations

import pytest

from drivenvh.solvers import build_aot
from drivenvh.solvers.compiled import EXPORTS


def test_wide_kernels_are_exported_and_not_scalar() -> None:
    assert build_aot.WIDE_VECTORS <= set(EXPORTS)
    assert not build_aot.WIDE_VECTORS & build_aot.SCALAR_LOOPS


@pytest.mark.parametrize("features, expected", [
    ("+avx2,+avx512f,+fma", "+avx2,+avx512f,+fma,-prefer-256-bit"),
    ("+avx2,-avx512f,+fma", None),
    ("+avx2,+fma", None),
    ("+avx2,+avx512fp16", None),          # another AVX-512 extension is not the foundation
])
def test_wide_features_need_avx512f(monkeypatch: pytest.MonkeyPatch, features: str, expected: str | None) -> None:
    monkeypatch.delenv("DRIVENVH_AOT_CPU", raising=False)
    monkeypatch.setattr(build_aot, "_cpu", lambda: ("somecpu", features))
    assert build_aot._wide_features() == expected


def test_wide_features_off_for_a_named_cpu(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("DRIVENVH_AOT_CPU", "x86-64-v3")
    monkeypatch.setattr(build_aot, "_cpu", lambda: ("x86-64-v3", "+avx512f"))
    assert build_aot._wide_features() is None
