"""The rattle chain builder as it was before networks (frozen copy): the oracle of the preset expansion.

This is drivenvh/runners/rattle.py's ``build_system`` at the commit before networks existed, kept
verbatim so that tests/assembly/test_network_assembly.py can check the expansion of the presets
into a network reproduces its arrays bit for bit (hence every bundled example's results).
"""

import math
from pathlib import Path
from typing import Any

import numpy as np

from drivenvh import units as U
from drivenvh.assembly.rattle import AMPLITUDE_FLOOR, ChainInfo, _excitation, _fundamental_order
from drivenvh.errors import ScenarioError
from drivenvh.physics import gearset, oil
from drivenvh.physics.isolation import stage_tables
from drivenvh.scenario.transmission import ConstantViscousDrag, OilDrag

DEFAULT_DAMPING_RATIO = 0.05


def _drag_parts(drag: Any, oil_spec: Any, speed: float, temperature: float | None = None
                ) -> tuple[float, float, list[str]]:
    """(constant, viscous) drag of one body, linearised about ``speed``. [N*m], [N*m*s/rad]"""
    if isinstance(drag, ConstantViscousDrag):
        return drag.constant_torque, drag.viscous_coefficient, []
    assert isinstance(drag, OilDrag)
    temp = oil_spec.temperature if temperature is None else temperature
    nu = float(oil.kinematic_viscosity(temp, oil_spec.viscosity_40, oil_spec.viscosity_100))
    mu = float(oil.dynamic_viscosity(nu, oil_spec.density))
    c_v = float(oil.petroff_coefficient(mu, drag.bearing_radius, drag.bearing_length,
                                        drag.radial_clearance))
    const, notes = drag.constant_torque, []
    if nu < 2e-6:
        notes.append(f"oil viscosity {nu * 1e6:.2f} cSt at {temp - 273.15:.0f} degC is below the "
                     "2 cSt validity limit of the Walther line")
    ch = drag.churning
    if ch is not None:
        t_ch = float(oil.churning_torque(speed, nu, oil_spec.density, ch.pitch_radius, ch.face_width,
                                         ch.immersion_depth, ch.oil_volume))
        # T ~ omega^0.59 (exponents of the correlation): tangent line at the nominal speed
        slope = 0.59 * t_ch / speed
        const += t_ch - slope * speed
        c_v += slope
        re = oil.churning_reynolds(speed, nu, ch.pitch_radius, ch.face_width)
        if re > oil.CHURNING_RE_LIMIT:
            notes.append(f"churning Reynolds number {re:.0f} exceeds {oil.CHURNING_RE_LIMIT:.0f}: "
                         "laminar correlation extrapolated")
    return const, c_v, notes



def build_system(spec: Any, *, base_dir: Path, speed: float) -> tuple[Any, ChainInfo]:
    """Translate a scenario into kernel arrays at one engine speed.

    Parameters
    ----------
    spec : drivenvh.scenario.model.Scenario
        Validated scenario.
    base_dir : Path
        Folder of the scenario file (for engine data files).
    speed : float
        Mean engine speed. [rad/s]

    Returns
    -------
    system : drivenvh.solvers.TorsionalSystem
        Plain-array model (body 0 carries the excitation).
    info : ChainInfo
        Body and mesh names, nominal speeds, periods, drags.

    Notes
    -----
    Bodies, in order: crank (engine + flywheel / DMF primary), [DMF secondary], input shaft,
    [layshaft], one wheel per gear pair. With ``excitation: {type: orders, applied_at:
    transmission_input}`` the isolation is bypassed and body 0 is the input shaft.
    """
    from drivenvh.solvers import TorsionalSystem

    tr = spec.transmission
    mean, orders, amps, phases, at_crank = _excitation(spec, base_dir, speed)
    keep = amps > AMPLITUDE_FLOOR * max(float(np.max(amps, initial=0.0)), 1e-300)
    orders, amps, phases = orders[keep], amps[keep], phases[keep]
    names: list[str] = []
    inertia: list[float] = []
    nominal: list[float] = []
    springs: list[tuple[int, int, np.ndarray, np.ndarray, float]] = []
    friction: list[tuple[int, int, float, float]] = []
    drag_c: list[float] = []
    drag_v: list[float] = []
    warnings: list[str] = []

    def body(name: str, j: float, w: float, c0: float = 0.0, cv: float = 0.0) -> int:
        names.append(name)
        inertia.append(j)
        nominal.append(w)
        drag_c.append(c0)
        drag_v.append(cv)
        return len(names) - 1

    input_spring = None
    if at_crank:
        iso = spec.isolation
        if iso.type == "single_mass":
            crank = body("crank", spec.engine.inertia + iso.flywheel_inertia, speed)
            shaft = body("input_shaft", tr.input_inertia, speed)
            a, k = stage_tables(iso.damper_stiffness, [s.angle for s in iso.damper_stages],
                                [s.stiffness for s in iso.damper_stages])
            springs.append((crank, shaft, a, k, iso.damper_damping))
            if iso.hysteresis_torque > 0:
                friction.append((crank, shaft, iso.hysteresis_stick_stiffness, iso.hysteresis_torque))
            input_spring = 0
        else:
            crank = body("crank", spec.engine.inertia + iso.primary_inertia, speed)
            sec = body("secondary", iso.secondary_inertia, speed)
            shaft = body("input_shaft", tr.input_inertia, speed)
            a, k = stage_tables(iso.arc_spring_stiffness, [s.angle for s in iso.arc_spring_stages],
                                [s.stiffness for s in iso.arc_spring_stages])
            springs.append((crank, sec, a, k, iso.arc_spring_damping))
            if iso.hysteresis_torque > 0:
                friction.append((crank, sec, iso.hysteresis_stick_stiffness, iso.hysteresis_torque))
            springs.append((sec, shaft, np.array([0.0]), np.array([iso.clutch_stiffness]),
                            iso.clutch_damping))
            input_spring = 1
    else:
        shaft = body("input_shaft", tr.input_inertia, speed)
    if tr.input_drag is not None:
        drag_c[shaft] += tr.input_drag.constant_torque
        drag_v[shaft] += tr.input_drag.viscous_coefficient

    meshes: list[tuple[int, int, Any, str, str]] = []   # pinion, wheel, geometry, name, kind
    shaft_of = {"input": shaft}
    if tr.layshaft is not None:
        ls = tr.layshaft
        rp, rw = ls.base_radii()
        w_ls = speed * rp / rw
        c0, cv, notes = _drag_parts(ls.drag, tr.oil, w_ls)
        warnings += [f"{ls.name}: {n}" for n in notes]
        lay = body("layshaft", ls.inertia, w_ls, c0, cv)
        meshes.append((shaft, lay, ls, ls.name, "constant_mesh"))
        shaft_of["layshaft"] = lay
    for pair in tr.pairs:
        p = shaft_of[pair.shaft]
        rp, rw = pair.base_radii()
        w_w = nominal[p] * rp / rw
        c0, cv, notes = _drag_parts(pair.drag, tr.oil, w_w)
        warnings += [f"{pair.name}: {n}" for n in notes]
        w = body(f"wheel_{pair.name}", pair.wheel_inertia, w_w, c0, cv)
        meshes.append((p, w, pair, pair.name, pair.state))

    nominal_arr = np.array(nominal)
    drag_nominal = np.array(drag_c) + np.array(drag_v) * nominal_arr
    load = tr.load
    load_body = None
    if load.type != "none":
        if load.at == "crank":
            load_body = 0 if at_crank else None
            if load_body is None:
                raise ScenarioError("transmission.load.at: crank needs an excitation through the "
                                    "isolation (excitation.applied_at: crank or type: engine)")
        elif load.at == "input_shaft":
            load_body = shaft
        else:
            load_body = next(m[1] for m in meshes if m[4] == "engaged")
        if load.type == "viscous":
            drag_v[load_body] += load.coefficient
        else:
            if mean <= 0:
                raise ScenarioError(f"transmission.load: matched_viscous needs a positive mean torque, "
                                    f"the excitation has {mean:.3g} N*m at {speed / U.RPM_TO_RAD_PER_S:.0f} "
                                    "rpm; give load type: viscous with a coefficient")
            # power balance at the nominal speeds: c omega_load^2 + sum D_i omega_i = T_mean Omega,
            # so the mean speed is the nominal one (drags taken at their nominal speeds)
            absorbed = mean * speed - float(np.sum(drag_nominal * nominal_arr))
            if absorbed <= 0:
                raise ScenarioError(f"transmission.load: the drags ({np.sum(drag_nominal):.3g} N*m) absorb "
                                    f"more than the mean torque {mean:.3g} N*m: no matched load exists")
            drag_v[load_body] += absorbed / nominal[load_body] ** 2

    n_s = max((len(s[2]) for s in springs), default=1)
    s_ang = np.zeros((len(springs), n_s))
    s_k = np.zeros((len(springs), n_s))
    for i, s in enumerate(springs):
        s_ang[i, : len(s[2])] = s[2]
        s_k[i, : len(s[3])] = s[3]
    m_bodies = np.array([[m[0], m[1]] for m in meshes], dtype=np.int64).reshape(-1, 2)
    m_radii = np.array([m[2].base_radii() for m in meshes]).reshape(-1, 2)
    jarr = np.array(inertia)
    m_k = np.array([m[2].mesh_stiffness for m in meshes])
    m_eq = gearset.equivalent_mass(jarr[m_bodies[:, 0]], jarr[m_bodies[:, 1]], m_radii[:, 0],
                                   m_radii[:, 1]) if meshes else np.zeros(0)
    m_c = np.array([m[2].mesh_damping if m[2].mesh_damping is not None else
                    2.0 * (m[2].mesh_damping_ratio if m[2].mesh_damping_ratio is not None
                           else DEFAULT_DAMPING_RATIO) * math.sqrt(m[2].mesh_stiffness * meq)
                    for m, meq in zip(meshes, m_eq, strict=True)])
    law = np.array([gearset.LAW_NON_PULLING if m[2].contact_law == "non_pulling" else
                    gearset.LAW_KELVIN_VOIGT for m in meshes], dtype=np.int64)

    system = TorsionalSystem(
        inertia=jarr,
        spring_bodies=np.array([[s[0], s[1]] for s in springs], dtype=np.int64).reshape(-1, 2),
        spring_stage_angle=s_ang, spring_stage_stiffness=s_k,
        spring_damping=np.array([s[4] for s in springs]),
        friction_bodies=np.array([[f[0], f[1]] for f in friction], dtype=np.int64).reshape(-1, 2),
        friction_stiffness=np.array([f[2] for f in friction]),
        friction_torque=np.array([f[3] for f in friction]),
        mesh_bodies=m_bodies, mesh_radii=m_radii, mesh_stiffness=m_k, mesh_damping=m_c,
        mesh_backlash=np.array([m[2].backlash for m in meshes]), mesh_law=law,
        drag_constant=np.array(drag_c), drag_viscous=np.array(drag_v),
        excitation_body=0, excitation_mean=mean, excitation_omega=orders * speed,
        excitation_amplitude=amps, excitation_phase=phases,
    )
    cyl = spec.engine.cylinders
    strokes = spec.engine.strokes
    engine_cycle = (4.0 if strokes == 4 else 2.0) * math.pi / speed
    fund = _fundamental_order(orders) if orders.size else 1.0
    info = ChainInfo(
        speed=speed, body_names=names, nominal_speed=nominal_arr,
        mesh_names=[m[3] for m in meshes], mesh_kind=[m[4] for m in meshes],
        input_spring=input_spring, excitation_orders=orders,
        excitation_period=2.0 * math.pi / (fund * speed), firing_period=engine_cycle / cyl,
        engine_cycle_period=engine_cycle, drag_nominal=drag_nominal, load_body=load_body,
        warnings=warnings)
    return system, info


