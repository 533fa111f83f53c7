"""Generate drivenvh/solvers/_rk4_chain.py: RK4 steps on scalars for an isolator chain driving a hub star.

Run by `make generate`; tests/interface/test_generated.py checks the committed file is its output.
The network: body 0 (excited, the engine side) joined to body 1 (the hub, e.g. a gearbox input
shaft) by one staged spring and one friction element; the hub drives bodies 2..N+1 (N = 2..4) through
one gear mesh each.  Each generated right-hand side performs the floating-point operations of
drivenvh.solvers._rk4._rhs_t for that network in the same order (bodies' drag, the excitation, the
spring, the meshes in table order, the friction element, then the inverse inertia), so the steps
are bit for bit the general ones.
"""

from pathlib import Path

N_WHEELS = (2, 3, 4)
NMAX = N_WHEELS[-1]
NB_MAX = NMAX + 2
SPRING_SLOT = 3 * NB_MAX               # spring damping, after (drag_c, drag_v, 1/J) per body
MESH_SLOT = SPRING_SLOT + 1            # 6 per mesh: (r_p, r_w, k, c, b/2, law)
FRICTION_SLOT = MESH_SLOT + 6 * NMAX   # (stick stiffness, slip torque)
N_Q = FRICTION_SLOT + 2


def _rhs(n):
    wheels = range(2, n + 2)
    L = []
    a = L.append
    ws = ", ".join(f"w{k}" for k in range(n + 2))
    xs = ", ".join(f"x{k}" for k in wheels)
    rs = ", ".join(f"r{k}" for k in wheels)
    a('@njit(cache=True, inline="always", _nrt=False, error_model="numpy")')
    a(f"def rhs_chain{n}({ws}, phi, {xs}, tf, texc, {rs}, q, sang, sk):")
    a(f'    """Derivatives of the chain network with {n} wheels on scalars: body accelerations, the spring\'s')
    a("    twist rate, the mesh speeds and the friction torque's rate. ``phi``: spring twist [rad]; ``x2..``:")
    a("    mesh displacements [m]; ``tf``: friction torque [N*m]; ``texc``: excitation torque [N*m]; ``r2..``:")
    a("    the meshes' regimes; ``q``: :func:`chain_constants`; ``sang, sk``: the spring's stage angles [rad]")
    a('    and stiffnesses [N*m/rad]."""')
    for k in range(n + 2):
        a(f"    a{k} = -q[{3 * k}] - q[{3 * k + 1}] * w{k}")
    a("    a0 += texc + 0.0   # the general path adds the (zero) engine torque to the excitation")
    a("    dw = w0 - w1")
    a("    mag = abs(phi)")
    a("    tq = 0.0")
    a("    for j in range(sk.shape[0]):")
    a("        d = mag - sang[j]")
    a("        if d > 0.0:")
    a("            tq += sk[j] * d")
    a("    if phi < 0.0:")
    a("        tq = -tq")
    a(f"    tq += q[{SPRING_SLOT}] * dw")
    a("    a0 -= tq")
    a("    a1 += tq")
    for k in wheels:
        o = MESH_SLOT + 6 * (k - 2)
        a(f"    rp, rw, km, cm, hb, law = q[{o}], q[{o + 1}], q[{o + 2}], q[{o + 3}], q[{o + 4}], q[{o + 5}]")
        a(f"    v{k} = rp * w1 - rw * w{k}")
        a("    force = 0.0")
        a(f"    if r{k} == 1:")
        a(f"        force = km * (x{k} - hb) + cm * v{k}")
        a("        if law != 0.0 and force < 0.0:")
        a("            force = 0.0")
        a(f"    elif r{k} == -1:")
        a(f"        force = km * (x{k} + hb) + cm * v{k}")
        a("        if law != 0.0 and force > 0.0:")
        a("            force = 0.0")
        a("    a1 -= rp * force")
        a(f"    a{k} += rw * force")
    a("    dwf = w0 - w1")
    a("    a0 -= tf")
    a("    a1 += tf")
    a("    dtf = 0.0")
    a(f"    if abs(tf) < q[{FRICTION_SLOT + 1}] or tf * dwf < 0.0:")
    a(f"        dtf = q[{FRICTION_SLOT}] * dwf")
    accs = ", ".join(f"a{k} * q[{3 * k + 2}]" for k in range(n + 2))
    vs = ", ".join(f"v{k}" for k in wheels)
    a(f"    return {accs}, dw, {vs}, dtf")
    return "\n".join(L) + "\n"


def _step(n):
    wheels = range(2, n + 2)
    m = 2 * n + 4   # scalars: n + 2 speeds, the twist, n mesh displacements, the friction torque
    L = []
    a = L.append
    a('@njit(cache=True, _nrt=False, error_model="numpy")')
    a(f"def rk4_chain{n}(y, f, h, t_mid, t_end, regime, q, sang, sk, y_end, f_end):")
    a(f'    """Classical RK4 of the chain network with {n} wheels from ``(y, f = y\')`` over ``h`` [s], excitation')
    a("    torque ``t_mid`` at the half step and ``t_end`` at the end [N*m]; ``q``: :func:`chain_constants`;")
    a("    ``sang, sk``: the spring's stage angles [rad] and stiffnesses [N*m/rad]; writes ``y_end`` and")
    a('    ``f_end = y\'(y_end)``."""')
    rs = ", ".join(f"regime[{k - 2}]" for k in wheels)
    a(f"    {', '.join(f'r{k}' for k in wheels)} = {rs}")
    for j in range(m):
        a(f"    y{j} = y[{j}]")
        a(f"    f{j} = f[{j}]")
    a("    hh = 0.5 * h")
    rr = ", ".join(f"r{k}" for k in wheels)

    def call(prefix, src, coef, texc):
        for j in range(m):
            a(f"    s{j} = y{j} + {coef} * {src}{j}")
        args = ", ".join(f"s{j}" for j in range(m))
        outs = ", ".join(f"{prefix}{j}" for j in range(m))
        a(f"    {outs} = rhs_chain{n}({args}, {texc}, {rr}, q, sang, sk)")

    call("a", "f", "hh", "t_mid")
    call("b", "a", "hh", "t_mid")
    call("c", "b", "h", "t_end")
    a("    h6 = h / 6.0")
    for j in range(m):
        a(f"    z{j} = y{j} + h6 * (f{j} + 2.0 * (a{j} + b{j}) + c{j})")
    outs = ", ".join(f"d{j}" for j in range(m))
    zs = ", ".join(f"z{j}" for j in range(m))
    a(f"    {outs} = rhs_chain{n}({zs}, t_end, {rr}, q, sang, sk)")
    for j in range(m):
        a(f"    y_end[{j}] = z{j}")
        a(f"    f_end[{j}] = d{j}")
    return "\n".join(L) + "\n"


HEADER = '''"""Register-resident RK4 steps of the rattle kernel for an isolator chain driving a hub star (generated).

Generated by tools/gen_chain_kernels.py (`make generate`); do not edit.
The network of :func:`chain_network`: body 0 (excited, the engine and flywheel) is joined to body 1
(the hub, a gearbox input shaft) by one spring with any number of stages and one friction element;
the hub drives bodies 2..N+1 (N = 2..4, the loose wheels) through one gear mesh each, mesh m to
body m + 2; no absorbers, differentials or crank-angle forcing (``scenarios/rattle-baseline.yaml``).
As :mod:`drivenvh.solvers._rk4_star` does for a bare star, the state and the stage derivatives stay
in local scalars instead of work arrays that may alias.  Every floating-point operation is the
general right-hand side's, in the same order, so the steps are bit for bit the general ones
(``tests/reference/test_rk4_chain_run.py``).
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, _nrt=False, error_model="numpy")
def chain_network(nb, ns, nm, nf, na, nd, forced, n, exc_body, sb, fb, mb):
    """N (2..4) if the network is body 0 (excited) joined to body 1 by spring 0 and friction element 0,
    body 1 driving bodies 2..N+1 through meshes 0..N-1 (mesh m to body m + 2), and nothing else, else 0.
    [-]

    ``nb, ns, nm, nf, na, nd``: numbers of bodies, springs, meshes, friction elements, absorbers and
    differentials; ``forced``: crank-angle forcing on; ``n``: state size; ``exc_body``: the excited
    body; ``sb, fb, mb``: spring, friction-element and mesh bodies.
    """
    if ns != 1 or nf != 1 or na != 0 or nd != 0 or forced or nm < 2 or nm > 4 or nb != nm + 2:
        return 0
    if n != nb + ns + nm + nf or exc_body != 0:
        return 0
    if sb[0, 0] != 0 or sb[0, 1] != 1 or fb[0, 0] != 0 or fb[0, 1] != 1:
        return 0
    for m in range(nm):
        if mb[m, 0] != 1 or mb[m, 1] != m + 2:
            return 0
    return nm


'''


def _constants():
    L = []
    a = L.append
    a('@njit(cache=True, _nrt=False, error_model="numpy")')
    a("def chain_constants(inv_j, drag_c, drag_v, sc, mp, fk, ft):")
    a('    """The constants of ``rhs_chainN`` for a :func:`chain_network`: per body ``(drag_c, drag_v, 1/J)``,')
    a("    the spring's damping, per mesh ``(r_p, r_w, k, c, b/2, law)``, the friction element's")
    a(f"    ``(stick stiffness, slip torque)``; slots for {NB_MAX} bodies and {NMAX} meshes, unused ones repeat")
    a('    body 0 and mesh 0. [mixed]"""')
    a("    nm = mp.shape[0]")
    a("    # short tuple displays, concatenated (a long display compiles to a list, which a kernel cannot build)")
    for k in range(NB_MAX):
        a(f"    i = {k} if nm + 2 > {k} else 0")
        a(f"    b{k} = (drag_c[i], drag_v[i], inv_j[i])")
    a("    s0 = (sc[0],)")
    for k in range(NMAX):
        a(f"    m = {k} if nm > {k} else 0")
        a(f"    g{k} = (" + ", ".join(f"mp[m, {j}]" for j in (0, 1, 2, 3, 4, 6)) + ")")
    a("    e0 = (fk[0], ft[0])")
    a("    return " + " + ".join([f"b{k}" for k in range(NB_MAX)] + ["s0"] + [f"g{k}" for k in range(NMAX)]
                               + ["e0"]))
    return "\n".join(L) + "\n"


def render() -> str:
    """The complete text of drivenvh/solvers/_rk4_chain.py."""
    return HEADER + _constants() + "\n\n" + "\n\n".join(_rhs(n) + "\n\n" + _step(n) for n in N_WHEELS)


TARGET = Path(__file__).resolve().parent.parent / "drivenvh" / "solvers" / "_rk4_chain.py"

if __name__ == "__main__":
    TARGET.write_text(render())
    print(f"wrote {TARGET}")
