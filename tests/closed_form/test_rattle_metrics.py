"""Metrics derived from a kernel result (drivenvh.metrics.rattle), on hand-made reductions."""

from dataclasses import replace

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from drivenvh.metrics import rattle as RM
from drivenvh.solvers.system import KernelResult


def _kernel_result(**kw):
    nm = 2
    kr = KernelResult(success=True, message="", method="rk4_event", t_record=1.0, t_end=3.0, cycle_period=0.5,
                      peak_force_drive=np.array([10.0, 2.0]), peak_force_coast=np.array([4.0, 5.0]),
                      rms_force=np.zeros(nm), impacts_drive=np.array([3, 0]), impacts_coast=np.array([1, 0]),
                      contact_fraction=np.zeros(nm), impact_energy=np.array([0.6, 0.0]),
                      cycle_peak_force=np.zeros((4, nm)), poincare=np.zeros((5, 1)), time=np.zeros(0),
                      mesh_x=np.zeros((0, nm)), mesh_v=np.zeros((0, nm)), mesh_force=np.zeros((0, nm)),
                      omega=np.zeros((0, 1)), final_state=np.zeros(1))
    return replace(kr, **kw)


def test_derived_metrics_by_hand():
    kr = _kernel_result()
    assert RM.record_window(kr) == 2.0                                    # 3 s - 1 s
    assert_array_equal(RM.peak_force(kr), [10.0, 5.0])                    # larger flank per mesh
    assert_array_equal(RM.impacts(kr), [4, 0])
    assert_allclose(RM.impacts_per_cycle(kr), [1.0, 0.0], rtol=1e-15)    # 4 impacts in 2 s / 0.5 s cycles
    assert_allclose(RM.coast_impact_share(kr), [0.25, 0.0], rtol=1e-15)  # 1 of 4; none -> 0, not nan
    assert_allclose(RM.rattle_index(kr), [0.3, 0.0], rtol=1e-15)         # 0.6 J over 2 s
