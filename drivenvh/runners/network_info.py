"""What ``drivenvh show --network`` prints: the scenario's network (or its presets expanded)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivenvh import units as U
from drivenvh.results import SummaryTable

if TYPE_CHECKING:
    from drivenvh.scenario.model import Scenario


def _params(el: Any) -> str:
    """The element's main parameters as ``name=value unit`` text (SI)."""
    t = el.type
    if t == "spring":
        out = f"k={el.stiffness:.6g} N*m/rad"
        if el.stages:
            out += " + stages " + ", ".join(f"{s.stiffness:.4g} beyond {s.angle:.4g} rad" for s in el.stages)
        if el.damping:
            out += f", c={el.damping:.4g} N*m*s/rad"
        if el.hysteresis_torque:
            out += f", friction {el.hysteresis_torque:.4g} N*m (stick {el.hysteresis_stick_stiffness:.4g} N*m/rad)"
        return out
    if t == "shaft":
        return (f"k={el.stiffness:.6g} N*m/rad, c={el.damping:.4g} N*m*s/rad, J={el.inertia:.4g} kg*m^2, "
                f"{el.segments} segment(s)")
    if t == "clutch":
        return f"{el.state}, slip {el.slip_torque:.4g} N*m, stick {el.stick_stiffness:.4g} N*m/rad"
    if t == "mesh":
        rp, rw = el.base_radii()
        if el.rigid:
            return f"rigid: omega_w = {rp / rw:.5g} omega_p (r_p={rp:.5g} m, r_w={rw:.5g} m)"
        damp = (f"c={el.mesh_damping:.4g} N*s/m" if el.mesh_damping is not None else
                f"zeta={el.mesh_damping_ratio if el.mesh_damping_ratio is not None else 0.05:g}")
        return (f"r_p={rp:.5g} m, r_w={rw:.5g} m, k={el.mesh_stiffness:.4g} N/m, {damp}, "
                f"backlash {el.backlash:.4g} m, {el.contact_law}")
    if t == "tyre":
        return f"k={el.stiffness:.4g} N/m, c={el.damping:.4g} N*s/m at r={el.wheel_radius:.4g} m"
    if t == "pendulum_absorber":
        return (f"{el.count} x {el.mass:.4g} kg, R={el.pivot_radius:.4g} m, l={el.pendulum_length():.4g} m, "
                f"order {el.tuning_order():.4g}, c={el.damping:.4g} N*m*s/rad")
    if t == "motor":
        return (f"rotor {el.rotor_inertia:.4g} kg*m^2, {el.bandwidth:.4g} Hz, delay {el.delay:.4g} s, "
                f"{el.max_torque:.4g} N*m, {el.max_power:.4g} W")
    if t == "drag":
        law = el.law
        if law.type == "constant_viscous":
            return f"constant_viscous {law.constant_torque:.4g} N*m + {law.viscous_coefficient:.4g} N*m*s/rad"
        return f"oil: bearing r={law.bearing_radius:.4g} m, L={law.bearing_length:.4g} m" + \
            (", churning" if law.churning is not None else "")
    if t == "differential":
        return "open: omega_c = (omega_l + omega_r)/2, T_l = T_r = T_c/2"
    if t == "load":
        return {"viscous": f"viscous {el.coefficient:.4g} N*m*s/rad", "constant": f"constant {el.torque:.4g} N*m",
                "matched_viscous": "matched_viscous (absorbs the mean engine torque)"}[el.law]
    return ""


def _joins(el: Any) -> str:
    if hasattr(el, "between"):
        return f"{el.between[0]} - {el.between[1]}"
    if el.type == "mesh":
        return f"{el.pinion} -> {el.wheel}"
    if el.type == "tyre":
        return f"{el.wheel} - {el.vehicle}"
    if el.type == "differential":
        return f"{el.carrier} = ({el.left} + {el.right})/2"
    return el.body


def network_tables(spec: Scenario, *, base_dir: Path) -> tuple[Any, list[SummaryTable]]:
    """Bodies and elements of the scenario's network, with nominal speeds at the operating point.

    Returns
    -------
    network : drivenvh.scenario.network.Network
        The network section (the scenario's, or its presets expanded).
    tables : list of SummaryTable
        Bodies (inertia, nominal speed, drag at it) and elements (type, bodies, parameters).
    """
    from drivenvh.assembly.network import assemble, scenario_network
    from drivenvh.runners.modes import _excitation

    network, labels = scenario_network(spec)
    speed = float(spec.operating_point.speed)
    mean, orders, amps, phases, _ = _excitation(spec, network, base_dir, speed)
    asm = assemble(network, speed=speed, excitation_mean=mean, excitation_orders=orders, excitation_amplitudes=amps,
                   excitation_phases=phases, labels=labels, for_simulation=False)
    origin = "network section" if spec.network is not None else "expanded from isolation + transmission"
    # physical speeds (bodies beyond a rigid mesh are referred through it; merged bodies listed too)
    phys = asm.nominal_speed * asm.scale
    bodies = [[name, float(asm.system.inertia[i] / asm.scale[i] ** 2), float(phys[i]),
               float(phys[i]) / U.RPM_TO_RAD_PER_S, float(asm.drag_nominal[i] / asm.scale[i])]
              for i, name in enumerate(asm.body_names)]
    for name, carrier in asm.merged.items():
        w = float(asm.nominal_speed[asm.body_names.index(carrier)]) * asm.body_scale(name)
        bodies.append([f"{name} (on {carrier}, rigid)", float(network.bodies[name].inertia), w,
                       w / U.RPM_TO_RAD_PER_S, 0.0])
    kinds = dict(zip(asm.mesh_names, asm.mesh_kind, strict=True))
    elements = []
    for name, el in network.elements.items():
        role = kinds.get(name, "")
        elements.append([name, el.type + (f" ({role})" if role and el.type == "mesh" else ""), _joins(el),
                         _params(el)])
    return network, [
        SummaryTable(f"Bodies of '{spec.name}' ({origin}) at {speed / U.RPM_TO_RAD_PER_S:.0f} rpm",
                     [("body", ""), ("inertia", U.KG_M2), ("nominal speed", U.RAD_PER_S), ("", U.RPM),
                      ("drag at it", U.NEWTON_METRE)], bodies),
        SummaryTable("Elements", [("element", ""), ("type", ""), ("joins", ""), ("parameters (SI)", "")], elements),
    ]
