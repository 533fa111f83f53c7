"""A linearised network as the tip-in plant: state space, outputs and the steady start.

State ``x = [q (element deformations, ne) | omega (coordinate speeds, n)]`` with
``q_e = g_e^T theta`` for every stiffness element of
:class:`drivenvh.analysis.modes.LinearNetwork` (springs, meshes, stuck friction, absorbers), so a
free-free network has no drifting absolute angle.  Input ``u = [T_engine, 1]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivenvh.errors import ScenarioError


@dataclass(frozen=True)
class NetworkStateSpace:
    """``x' = A x + B u`` of a network plant and what the tip-in runner reads from it (SI)."""

    A: np.ndarray              # (nx, nx) [1/s]
    B: np.ndarray              # (nx, 2) for u = [T_engine, 1]
    A_no_road: np.ndarray      # A without the road load's viscous part (the shuffle mode's definition)
    accel: tuple[np.ndarray, np.ndarray]   # a = C x + D u, vehicle acceleration [m/s^2]
    shaft: tuple[np.ndarray, np.ndarray]   # torque of the named element [N*m] (zeros without one)
    speed_index: int           # state index of the input (motor, else engine) body's speed [-]
    input_body: int            # coordinate receiving the torque request [-]
    measure_row: np.ndarray    # omega_engine - i omega_vehicle (overall twist rate at the engine) [rad/s]
    engine_inertia: float      # [kg*m^2]
    dc_accel: float            # rigid-body vehicle acceleration per engine torque [m/s^2/(N*m)]
    road_torque: float         # road load + drags referred to the engine at the nominal speeds [N*m]
    nominal: np.ndarray        # nominal speed of every coordinate [rad/s]
    constant_torque: np.ndarray  # constant load torques on the coordinates [N*m]


def network_state_space(asm, lin, *, vehicle: str, wheel_radius: float, road_load_constant: float,
                        road_load_linear: float, shaft: str | None = None) -> NetworkStateSpace:
    """Tip-in plant of an assembled, linearised network.

    Parameters
    ----------
    asm : drivenvh.assembly.network.Assembled
        With an engine element (the torque input) and nominal speeds.
    lin : drivenvh.analysis.modes.LinearNetwork
        Its linear model (meshes in contact, friction stuck).
    vehicle : str
        Body whose speed times ``wheel_radius`` is the road speed. [-]
    wheel_radius : float
        ``r``. [m]
    road_load_constant, road_load_linear : float
        ``F0`` [N] and ``F1`` [N*s/m]: torque ``r F0 + r^2 F1 omega_vehicle`` on the vehicle body.
    shaft : str, optional
        Element whose torque ``k q + c g^T omega`` is the reported shaft torque. [-]

    Returns
    -------
    NetworkStateSpace

    Notes
    -----
    ``q' = G omega``; ``M omega' = -G^T (k q + c G omega) - C_g omega + e_engine T_engine - T_const``
    (``G`` rows are the element gains, ``C_g`` the damping to ground: drags, loads, road).  With open
    differentials ``omega`` are the coordinates' speeds (every body but the carriers), ``M = T^T M T``,
    ``G T`` and ``T^T T_const`` (:class:`drivenvh.analysis.modes.LinearNetwork`); the input body and
    the vehicle may not be carriers.
    """
    sys_ = asm.system
    lashed = [n for n, b in zip(asm.mesh_names, sys_.mesh_backlash, strict=True) if b > 0]
    if len(lashed) > 1:
        raise ScenarioError(f"network.elements.{lashed[1]}: the tip-in plant takes backlash on one mesh only "
                            f"('{lashed[0]}' has some already): give the others backlash 0")
    if asm.ground:
        raise ScenarioError(f"network: {asm.ground_names[0]} holds the driveline to ground; a tip-in plant "
                            "must be free")
    carriers = {asm.body_names[c]: name for name, c, _l, _r in asm.differentials}
    if vehicle in carriers:
        raise ScenarioError(f"driveline.vehicle: '{vehicle}' is the carrier of the differential "
                            f"'{carriers[vehicle]}' (not a coordinate); name the body the tyres drive")
    if vehicle not in lin.dofs:
        raise ScenarioError(f"driveline.vehicle: unknown body '{vehicle}'; bodies are: {', '.join(lin.dofs)}")
    n = lin.M.shape[0]
    G = lin.gains
    ne = G.shape[0]
    k, c = lin.stiffness, lin.damping
    C_el = (G.T * c) @ G
    C_g = lin.C - C_el
    iv = lin.dofs.index(vehicle)
    if asm.motor is not None:
        ie = asm.motor[1]                 # a tip-in through the electric machine
    elif asm.has_engine:
        ie = int(sys_.excitation_body)
    else:
        raise ScenarioError("network.elements: a tip-in needs a torque input: an engine or a motor element")
    if asm.body_names[ie] in carriers:
        raise ScenarioError(f"network.elements.{carriers[asm.body_names[ie]]}: the tip-in torque acts on its "
                            f"carrier '{asm.body_names[ie]}'; put the engine or motor on a body before the "
                            "differential")
    # open differentials: the coordinates q are the bodies but the carriers (theta = T q), body torques
    # act on them as T^T f, nominal speeds are those of the kept bodies
    T = lin.expansion
    n_all = len(lin.all_dofs)
    body_torque = np.zeros(n_all)
    body_torque[: sys_.n_bodies] = sys_.drag_constant
    nominal_all = np.zeros(n_all)
    nominal_all[: sys_.n_bodies] = asm.nominal_speed
    if T is not None:
        ie = lin.dofs.index(asm.body_names[ie])
        t_const = T.T @ body_torque
        nominal = nominal_all[[lin.all_dofs.index(d) for d in lin.dofs]]
    else:
        t_const, nominal = body_torque, nominal_all
    road_c = road_load_linear * wheel_radius**2
    t_const[iv] += road_load_constant * wheel_radius
    Minv = np.linalg.inv(lin.M)

    def system(c_road: float) -> np.ndarray:
        Cg = C_g.copy()
        Cg[iv, iv] += c_road
        A = np.zeros((ne + n, ne + n))
        A[:ne, ne:] = G
        A[ne:, :ne] = -Minv @ (G.T * k)
        A[ne:, ne:] = -Minv @ (C_el + Cg)
        return A

    A = system(road_c)
    B = np.zeros((ne + n, 2))
    B[ne:, 0] = Minv[:, ie]
    B[ne:, 1] = -Minv @ t_const
    accel = (wheel_radius * A[ne + iv], wheel_radius * B[ne + iv])
    sc, sd = np.zeros(ne + n), np.zeros(2)
    if shaft is not None:
        if shaft not in lin.element_names:
            raise ScenarioError(f"driveline.shaft: unknown element '{shaft}'; elements with stiffness are: "
                                f"{', '.join(lin.element_names)}")
        e = lin.element_names.index(shaft)
        sc[e] = k[e]
        sc[ne:] = c[e] * G[e]
    ratio = nominal[ie] / nominal[iv]
    measure = np.zeros(ne + n)
    measure[ne + ie], measure[ne + iv] = 1.0, -ratio
    ref = nominal / nominal[ie]
    j_ref = float(ref @ lin.M @ ref)
    # losses at the nominal speeds referred to the engine (power balance)
    loss = t_const + (C_g @ nominal) + np.eye(n)[iv] * road_c * nominal[iv]
    road_torque = float(loss @ ref)
    return NetworkStateSpace(A=A, B=B, A_no_road=system(0.0), accel=accel, shaft=(sc, sd), speed_index=ne + ie,
                             input_body=ie, measure_row=measure, engine_inertia=float(lin.M[ie, ie]),
                             dc_accel=wheel_radius / (ratio * j_ref), road_torque=road_torque, nominal=nominal,
                             constant_torque=t_const)


def quasi_steady_state(ss: NetworkStateSpace, lin, engine_torque: float, engine_body: int) -> np.ndarray:
    """Start state: nominal speed ratios, one common acceleration, elements carrying the torque flow.

    Parameters
    ----------
    ss : NetworkStateSpace
        From :func:`network_state_space`.
    lin : drivenvh.analysis.modes.LinearNetwork
        Its linear model.
    engine_torque : float
        Torque held before the event. [N*m]
    engine_body : int
        Coordinate receiving it. [-]

    Returns
    -------
    ndarray, shape (nx,)
        ``[q, omega]``: steady (zero acceleration) when the torque equals ``ss.road_torque``. [SI]

    Notes
    -----
    With ``omega = Omega n`` (``n`` the nominal ratios) and ``omega' = alpha n``, power balance gives
    ``alpha = (T_e - T_loss) / (n^T M n)`` (``T_loss = n^T (T_const + C_g omega)``), and the
    deformations are ``q = G theta`` with ``K theta = e T_e - T_const - C_g omega - alpha M n``
    (least squares on the singular ``K`` of the free network), so loops split the torque by their
    stiffnesses.
    """
    n = lin.M.shape[0]
    ne = lin.gains.shape[0]
    ie = int(engine_body)
    ref = ss.nominal / ss.nominal[ie]
    # ground damping with the road's viscous part (which is in A, not in lin.C)
    Cg_total = -lin.M @ ss.A[ne:, ne:] - (lin.gains.T * lin.damping) @ lin.gains
    rhs = -ss.constant_torque - Cg_total @ ss.nominal
    rhs[ie] += engine_torque
    alpha = float(ref @ rhs) / float(ref @ lin.M @ ref)
    rhs = rhs - alpha * (lin.M @ ref)
    # elastic solution K theta = rhs (rhs balanced: the rigid-body component is alpha), q = G theta:
    # deformations compatible around loops (statically indeterminate splits follow the stiffnesses)
    K = (lin.gains.T * lin.stiffness) @ lin.gains
    theta, *_ = np.linalg.lstsq(K, rhs, rcond=None)
    x0 = np.zeros(ne + n)
    x0[:ne] = lin.gains @ theta
    x0[ne:] = ss.nominal
    return x0



def lash_regimes(ss: NetworkStateSpace, lin, element: int, half_gap: float, accel_row: int, accel_gain: float
                 ) -> tuple[list[np.ndarray], list[np.ndarray], list[tuple], list[tuple], np.ndarray]:
    """The three lash regimes of a plant whose element ``element`` is a mesh with backlash.

    Parameters
    ----------
    ss : NetworkStateSpace
        The plant with the mesh in contact (:func:`network_state_space`).
    lin : drivenvh.analysis.modes.LinearNetwork
        Its linear model.
    element : int
        Index of the lash mesh among ``lin.element_names``. [-]
    half_gap : float
        Half the mesh's backlash along its line of action. [m]
    accel_row : int
        State index of the vehicle coordinate's speed. [-]
    accel_gain : float
        Acceleration per angular acceleration of that coordinate (the wheel radius, referred). [m]

    Returns
    -------
    A, B : list of ndarray
        Per regime 0 drive contact (``x >= b/2``), 1 free play, 2 coast contact (``x <= -b/2``), with
        the state permuted so the mesh displacement ``x`` (gap included) is ``x[0]``. [1/s], [-]
    accel, shaft : list of (C, D)
        The outputs per regime (same permutation). [m/s^2], [N*m]
    perm : ndarray of int
        New state order (old indices). [-]

    Notes
    -----
    In contact the mesh force is ``k (x -+ b/2) + c v``: the contact plant plus the constant
    ``+-k b/2`` through the element's gains on the constant input; in free play the element's
    stiffness and damping leave ``A``.  The shaft output, if it is this mesh, gets the same offsets.
    """
    ne = lin.gains.shape[0]
    nx = ss.A.shape[0]
    g = lin.gains[element]
    k, c = float(lin.stiffness[element]), float(lin.damping[element])
    Minv = np.linalg.inv(lin.M)
    perm = np.array([element, *[i for i in range(nx) if i != element]])
    shaft_is_lash = bool(ss.shaft[0][element] != 0.0)
    out_a, out_b, out_acc, out_shaft = [], [], [], []
    for regime in (0, 1, 2):
        A = ss.A.copy()
        B = ss.B.copy()
        sc, sd = ss.shaft[0].copy(), ss.shaft[1].copy()
        if regime == 1:
            A[ne:, element] = 0.0
            A[ne:, ne:] += Minv @ np.outer(g, g) * c
            if shaft_is_lash:
                sc[:] = 0.0
        else:
            side = 1.0 if regime == 0 else -1.0
            # F = k (x - side b/2) + c v: the offset is a constant torque -g^T F -> +g k side b/2
            B[ne:, 1] += Minv @ g * (k * side * half_gap)
            if shaft_is_lash:
                sd[1] -= float(ss.shaft[0][element]) * side * half_gap   # the shaft row may be referred
        out_a.append(A[np.ix_(perm, perm)])
        out_b.append(B[perm])
        out_acc.append((accel_gain * A[accel_row][perm], accel_gain * B[accel_row]))
        out_shaft.append((sc[perm], sd))
    return out_a, out_b, out_acc, out_shaft, perm
