"""Tip-in on a network: the plant of ``driveline: {type: network}`` and the motor as torque actuator.

The scenario's ``network`` is assembled at the operating speed, linearised (meshes in contact,
friction stuck, absorbers at mean speed) and written as the tip-in runner's :class:`Plant`
(docs/network.md).  A ``motor`` element takes the place of the engine's torque realisation.
"""

from __future__ import annotations

import math
from typing import Any

from drivenvh.errors import ScenarioError

TWO_PI = 2.0 * math.pi


def network_plant(spec: Any, speed: float, key: tuple) -> Any:
    """The tip-in :class:`~drivenvh.runners.tipin.Plant` of a network driveline at ``speed``.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        With ``driveline.type: network`` and a ``network`` section.
    speed : float
        Mean speed of the reference (engine) body. [rad/s]
    key : tuple
        Cache key of the plant's discretisations.

    Returns
    -------
    Plant
        ``kind="physical"``, one regime (no lash).
    """
    from drivenvh.analysis.modes import linearise_network
    from drivenvh.assembly.network import assemble
    from drivenvh.assembly.network_plant import network_state_space, quasi_steady_state
    from drivenvh.physics import driveline as dl
    from drivenvh.runners.tipin import Plant

    p = spec.driveline
    if spec.network is None:
        raise ScenarioError("driveline.type: network needs a `network` section (docs/network.md)")
    if spec.controller.assumed_payload is not None:
        raise ScenarioError("controller.assumed_payload needs driveline type physical (a network has no payload "
                            "field; change the vehicle body's inertia instead)")
    asm = assemble(spec.network, speed=speed, for_simulation=False)
    if asm.absorbers:
        raise ScenarioError(f"network.elements.{asm.absorbers[0].name}: tip-in does not take pendulum absorbers")
    lin = linearise_network(asm)
    ss = network_state_space(asm, lin, vehicle=p.vehicle, wheel_radius=p.wheel_radius,
                             road_load_constant=p.road_load_constant, road_load_linear=p.road_load_linear,
                             shaft=p.shaft)
    drv = spec.driver
    if drv.profile == "table":
        base = drv.table[0].torque
    else:
        base = ss.road_torque if drv.base_torque is None else drv.base_torque
    x0 = quasi_steady_state(ss, lin, base, ss.input_body)
    omega, zeta = dl.oscillatory_modes(ss.A_no_road)
    if omega.size == 0:
        raise ScenarioError("network: the tip-in plant has no oscillatory mode (everything overdamped)")
    w, z = float(omega[0]), float(zeta[0])
    return Plant("physical", (ss.A,), (ss.B,), x0, base, w, z, w, z, (ss.accel,), (ss.shaft,), ss.speed_index,
                 speed, ss.measure_row, ss.engine_inertia, ss.dc_accel, 0.0, key)


def motor_controller(spec: Any) -> tuple[Any, list[str]]:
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
    if ctrl.realisation != "continuous":
        raise ScenarioError(f"controller.realisation: {ctrl.realisation} realises engine firings; a tip-in through "
                            f"the motor element '{name}' needs realisation: continuous")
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
