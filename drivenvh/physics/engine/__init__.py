"""Engine excitation torque: slider-crank kinematics, cylinder pressure, gas and inertia torque, orders.

Conventions (see ``docs/engine.md``)
------------------------------------
* ``theta`` is a crank angle [rad]. For one cylinder it is counted from that cylinder's firing top dead
  centre (TDC), also when the piston pin is offset (the crank angle of TDC is then not on the cylinder
  axis; it is removed here so that ``x(0) = 0`` always). For the engine it is counted from cylinder 1's
  firing TDC, and cylinder ``i`` sees ``theta - firing_angle[i]``.
* One working cycle spans ``cycle_angle = pi * strokes`` [rad]: 4*pi for a 4-stroke, 2*pi for a 2-stroke.
* An engine *order* ``k`` is cycles per crank revolution [-]; a torque is written
  ``T(theta) = mean + sum_k A_k cos(k theta + phi_k)``.
* Piston displacement ``x`` is counted from TDC towards BDC; a positive gas force pushes towards BDC.

The package re-exports the public names of its modules: :mod:`.kinematics`, :mod:`.pressure`,
:mod:`.torque`, :mod:`.firing`, :mod:`.orders`.
"""

from __future__ import annotations

from drivenvh.physics.engine.firing import (
    DEFAULT_FIRING_ORDERS,
    crank_throw_angles,
    firing_angles,
    firing_torque_pulse,
)
from drivenvh.physics.engine.kinematics import (
    CrankGeometry,
    piston_acceleration,
    piston_kinematics,
    stroke_length,
    tdc_crank_angle,
)
from drivenvh.physics.engine.orders import (
    TorqueHarmonics,
    firing_orders,
    fourier_series,
    order_spectrum,
)
from drivenvh.physics.engine.pressure import (
    GAS_EXCHANGE_WINDOW,
    TRACE_BLEND_START,
    TRACE_MOTORED_EXPONENT,
    WORK_QUADRATURE_POINTS,
    CylinderPressureModel,
    WiebeParameters,
    trace_pressure_model,
    wiebe_burned_fraction,
    wiebe_pressure_model,
    wrap_cycle,
)
from drivenvh.physics.engine.torque import (
    cylinder_torques,
    gas_torque,
    inertia_torque,
    mean_effective_torque,
    reciprocating_inertia,
)

__all__ = [
    "tdc_crank_angle", "piston_kinematics", "stroke_length", "piston_acceleration", "CrankGeometry",
    "GAS_EXCHANGE_WINDOW", "TRACE_MOTORED_EXPONENT", "TRACE_BLEND_START", "WORK_QUADRATURE_POINTS",
    "wiebe_burned_fraction", "WiebeParameters", "CylinderPressureModel", "wrap_cycle",
    "wiebe_pressure_model", "trace_pressure_model", "gas_torque", "reciprocating_inertia", "inertia_torque",
    "cylinder_torques", "mean_effective_torque", "DEFAULT_FIRING_ORDERS", "firing_torque_pulse",
    "firing_angles", "crank_throw_angles", "TorqueHarmonics", "order_spectrum", "fourier_series",
    "firing_orders",
]
