"""Tip-in on a network: a ``motor`` element takes the place of the engine's torque realisation.

The plant of ``driveline: {type: network}`` is :func:`drivenvh.assembly.network_plant.network_plant`
(docs/network.md).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from drivenvh.errors import ScenarioError

if TYPE_CHECKING:
    from drivenvh.scenario.model import Scenario

TWO_PI = 2.0 * math.pi


def motor_controller(spec: Scenario) -> tuple[Any, list[str]]:
    """The scenario with the controller's torque realisation replaced by the network's motor, if any.

    Returns
    -------
    spec : Scenario
        Unchanged without a motor element; else ``controller.torque_lag = 1/(2 pi bandwidth)``,
        ``transport_delay = delay``, ``max_torque = motoring_torque = min(T_max, P_max/omega)``
        at the motor's nominal speed.
    warnings : list of str
        What was replaced.
    """
    from drivenvh.assembly.network import assemble

    if spec.driveline.type != "network" or spec.network is None:
        return spec, []
    asm = assemble(spec.network, speed=spec.operating_point.speed, for_simulation=False)
    if asm.motor is None:
        return spec, []
    name, body, motor = asm.motor
    ctrl = spec.controller
    if ctrl.realisation == "motor":
        # the electric-machine realisation (controller.motor_*): the network's motor element is the machine
        new = ctrl.model_copy(update={"motor_bandwidth": motor.bandwidth, "motor_delay": motor.delay,
                                      "motor_max_torque": motor.max_torque, "motor_max_power": motor.max_power})
        note = (f"tip-in through motor '{name}': its bandwidth, delay, torque and power limits replace "
                "controller.motor_bandwidth, motor_delay, motor_max_torque and motor_max_power")
        return spec.model_copy(update={"controller": new}), [note]
    if ctrl.realisation != "continuous":
        raise ScenarioError(f"controller.realisation: {ctrl.realisation} realises engine firings; a tip-in through "
                            f"the motor element '{name}' needs realisation: continuous or motor")
    from drivenvh.physics.motor import motor_time_constant, motor_torque_limit

    w = abs(float(asm.nominal_speed[body]))
    limit = float(motor_torque_limit(w, motor.max_torque, motor.max_power))
    tau = float(motor_time_constant(motor.bandwidth))
    new = ctrl.model_copy(update={"torque_lag": tau, "transport_delay": motor.delay, "max_torque": limit,
                                  "motoring_torque": limit})
    note = (f"tip-in through motor '{name}': torque lag {tau * 1e3:.3g} ms (bandwidth {motor.bandwidth:g} Hz), "
            f"delay {motor.delay * 1e3:.3g} ms, limit {limit:.4g} N*m (min of max_torque and max_power at "
            f"{w / TWO_PI * 60:.0f} rpm) replace controller.torque_lag, transport_delay, max_torque and "
            "motoring_torque")
    return spec.model_copy(update={"controller": new}), [note]
