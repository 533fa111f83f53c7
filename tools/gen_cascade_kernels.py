"""Generate drivenvh/solvers/_cascade_generated.py: the unrolled cascade kernels (4 and 6 plant states).

Run by `make generate`; tests/interface/test_generated.py checks the committed file is its output.
"""

from pathlib import Path


def kernel(n):
    r = range(n)
    zs = ", ".join(f"z{i}" for i in r)
    L = []
    a = L.append
    a("@njit(cache=True, fastmath={'contract'}, _nrt=False, error_model=\"numpy\")   # contract: fused multiply-add")
    a(f"def cascade_outputs{n}(Phi, Gamma0, Gamma1, C, D, x0, u_start, u_end, step, every, filter_Phi, filter_Gamma0,")
    a("                      filter_Gamma1, filter_C, filter_D, filter_x0, lower, upper, delay_steps,")
    a("                      u_before, corr_steps, corr_deltas, fast, slow, requested, buf,")
    a("                      extremes):  # pragma: no cover - numba")
    a(f'    """Shaping filter -> clip -> transport delay -> plant of at most {n} states, in one pass.')
    a("")
    a("    Parameters")
    a("    ----------")
    a(f"    Phi, Gamma0, Gamma1 : ndarray, shapes ({n}, {n}), ({n}, 2), ({n}, 2)")
    a(f"        Plant from discretise_foh, input [torque or request, 1], zero-padded to {n} states. [-]")
    a(f"    C, D : ndarray, shapes (5, {n}), (5, 2)")
    a("        Plant outputs y = C x + D [u, 1], zero-padded. [-]")
    a(f"    x0 : ndarray, shape ({n},)")
    a("        Initial plant state, zero-padded. [mixed]")
    a("    u_start, u_end : ndarray, shape (n-1,)")
    a("        Filter input (the demand) at the start (right limit) and end (left limit) of each step.")
    a("        [N*m]")
    a("    step : float")
    a("        h. [s]")
    a("    every : int")
    a("        Outputs 2..4 and the request are kept every ``every`` steps (k = 0, every, ...). [-]")
    a("    filter_Phi, filter_Gamma0, filter_Gamma1 : ndarray, shapes (2, 2), (2, 1), (2, 1)")
    a("        Shaping filter from discretise_foh with one input, zero-padded to 2 states (all zeros")
    a("        with filter_D = 1 is the identity). [-]")
    a("    filter_C : ndarray, shape (2,)")
    a("        Filter output row. [-]")
    a("    filter_D : float")
    a("        Filter feed-through. [-]")
    a("    filter_x0 : ndarray, shape (2,)")
    a("        Initial filter state. [mixed]")
    a("    lower, upper : float")
    a("        Clipping limits of the filtered request. [N*m]")
    a("    delay_steps : int")
    a("        Transport delay between the clipped request and the plant input, in steps. [-]")
    a("    u_before : float")
    a("        Plant input during the first ``delay_steps`` steps. [N*m]")
    a("    corr_steps : ndarray of int64, shape (q,)")
    a("        Steps k, ascending, whose end state gets a correction (an input break inside the step). [-]")
    a(f"    corr_deltas : ndarray, shape (q, {n})")
    a("        The corrections added to the plant state after step k (drivenvh.solvers.substep), zero-padded.")
    a("        [state units]")
    a("    fast : ndarray, shape (2, n)")
    a("        Outputs 0 and 1 at every grid point (one row each); written. [mixed]")
    a("    slow : ndarray, shape (3, (n-1)//every + 1)")
    a("        Outputs 2, 3, 4 at every ``every``-th grid point (one row each); written. [mixed]")
    a("    requested : ndarray, shape ((n-1)//every + 1,)")
    a("        Clipped request at the start of the step at every ``every``-th grid point (the last grid")
    a("        point repeats the last step's); written. [N*m]")
    a("    buf : ndarray, shape (2, delay_steps + 1)")
    a("        Work array: the delay line (start and end values). [N*m]")
    a("    extremes : ndarray, shape (2,)")
    a("        Smallest and largest filtered request before clipping (at the start and end of every step;")
    a("        inf, -inf without steps); written. [N*m]")
    a("")
    a("    Notes")
    a("    -----")
    a("    The steps are those of lti_response2 (filter), np.clip, the delay line of simulate_chain and")
    a("    lti_outputs (plant), fused so that no intermediate request series is stored; every matrix")
    a("    entry is held in a local scalar, so the recursions stay in registers, and every output is")
    a("    written in the step that computes it (an earlier version stored the plant input and state of")
    a("    a block of steps and computed outputs 0 and 1 from that trace in a second loop: the same")
    a("    values, 4 % slower at best and 15 % at the median on a busy machine). Compiled with contraction")
    a("    to fused multiply-adds, the sums agree with those kernels to round-off (about 1e-11 relative")
    a("    after 21 000 lightly damped steps), not bit for bit.")
    a("    Generated text (the 4- and 6-state versions differ only in size).")
    a('    """')
    a("    m = u_start.size")
    for i in r:
        a("    " + ", ".join(f"p{i}{j}" for j in r) + " = " + ", ".join(f"Phi[{i}, {j}]" for j in r))
    a("    " + ", ".join(f"b{i}" for i in r) + " = " + ", ".join(f"Gamma0[{i}, 0]" for i in r))
    a("    " + ", ".join(f"c{i}" for i in r) + " = " + ", ".join(f"Gamma0[{i}, 1]" for i in r))
    a("    " + ", ".join(f"s{i}" for i in r) + " = " + ", ".join(f"Gamma1[{i}, 0]" for i in r))
    a("    " + ", ".join(f"s{i}" for i in r) + " = " + ", ".join(f"s{i} / step" for i in r))
    for i in range(5):
        a("    " + ", ".join(f"o{i}{j}" for j in r) + f", d{i}, e{i} = "
          + ", ".join(f"C[{i}, {j}]" for j in r) + f", D[{i}, 0], D[{i}, 1]")
    a("    " + zs + " = " + ", ".join(f"x0[{i}]" for i in r))
    a("    q00, q01, q10, q11 = filter_Phi[0, 0], filter_Phi[0, 1], filter_Phi[1, 0], filter_Phi[1, 1]")
    a("    f0, f1 = filter_Gamma0[0, 0], filter_Gamma0[1, 0]")
    a("    g0, g1 = filter_Gamma1[0, 0] / step, filter_Gamma1[1, 0] / step")
    a("    h0, h1, hd = filter_C[0], filter_C[1], filter_D")
    a("    w0, w1 = filter_x0[0], filter_x0[1]")
    a("    nbuf = delay_steps + 1")
    a("    buf_start = buf[0]")
    a("    buf_end = buf[1]")
    a("    for i in range(nbuf):")
    a("        buf_start[i] = u_before")
    a("        buf_end[i] = u_before")
    a("    slot = 0")
    a("    filtered = not (hd == 1.0 and h0 == 0.0 and h1 == 0.0)   # else the identity filter")
    a("    u = ue = r = u_before")
    a("    nq = corr_steps.size")
    a("    q = 0")
    a("    count = 0")
    a("    row = 0")
    a("    lowest, highest = math.inf, -math.inf")
    a("    for k in range(m + 1):")
    a("        if k < m:")
    a("            # the request at the start and the end of the step: filtered, clipped, delayed")
    a("            v, ve = u_start[k], u_end[k]")
    a("            if filtered:   # loop-invariant branches: the compiler hoists them out of the loop")
    a("                y = hd * v + h0 * w0 + h1 * w1")
    a("                dv = ve - v")
    a("                w0, w1 = (q00 * w0 + q01 * w1 + f0 * v + g0 * dv,")
    a("                          q10 * w0 + q11 * w1 + f1 * v + g1 * dv)")
    a("                v, ve = y, hd * ve + h0 * w0 + h1 * w1")
    a("            lowest, highest = min(lowest, v, ve), max(highest, v, ve)")
    a("            r, re = min(max(v, lower), upper), min(max(ve, lower), upper)")
    a("            if delay_steps > 0:")
    a("                buf_start[slot], buf_end[slot] = r, re")
    a("                slot = slot + 1 if slot + 1 < nbuf else 0   # next slot: written delay_steps steps ago")
    a("                u, ue = buf_start[slot], buf_end[slot]")
    a("            else:")
    a("                u, ue = r, re")
    def out(i, u="u", z="z"):
        return f"d{i} * {u} + e{i} + " + " + ".join(f"o{i}{j} * {z}{j}" for j in r)
    a(f"        fast[0, k] = {out(0)}")
    a(f"        fast[1, k] = {out(1)}")
    a("        if count == 0:")
    for i in range(2, 5):
        a(f"            slow[{i - 2}, row] = {out(i)}")
    a("            requested[row] = r")
    a("            row += 1")
    a("        count += 1")
    a("        if count == every:")
    a("            count = 0")
    a("        if k == m:")
    a("            break")
    a("        ds = ue - u")
    a(f"        {zs} = (")
    for i in r:
        a(f"            b{i} * u + c{i} + s{i} * ds + " + " + ".join(f"p{i}{j} * z{j}" for j in r) + ",")
    a("        )")
    a("        while q < nq and corr_steps[q] == k:   # exact sub-step input breaks (linear: superposed)")
    for i in r:
        a(f"            z{i} += corr_deltas[q, {i}]")
    a("            q += 1")
    a("    extremes[0] = lowest")
    a("    extremes[1] = highest")
    return "\n".join(L) + "\n"


def pair_kernel(n):
    """The two-run cascade kernel of ``n`` plant states (vector rows: n = 4)."""
    r = range(n)
    L = []
    a = L.append
    ab = ("a", "b")
    a("@njit(cache=True, fastmath={'contract'}, _nrt=False, error_model=\"numpy\")   # contract: fused multiply-add")
    a(f"def cascade_pair{n}(Phi, Gamma0, Gamma1, C, D, x0, step, every, lower, upper, delay_steps, u_before,")
    for x in ab:
        a(f"                 u_start_{x}, u_end_{x}, filter_Phi_{x}, filter_Gamma0_{x}, filter_Gamma1_{x}, filter_C_{x},")
        a(f"                 filter_D_{x}, filter_x0_{x}, corr_steps_{x}, corr_deltas_{x}, fast_{x}, slow_{x}, requested_{x},")
        a(f"                 buf_{x}, extremes_{x}" + ("," if x == "a" else "):  # pragma: no cover - numba"))
    a(f'    """Two runs of :func:`cascade_outputs{n}` through one plant, stepped side by side in one loop.')
    a("")
    a("    Parameters")
    a("    ----------")
    a("    Phi, Gamma0, Gamma1, C, D, x0, step, every, lower, upper, delay_steps, u_before")
    a(f"        Shared by both runs, as those of :func:`cascade_outputs{n}`: the plant [-], outputs [-], initial")
    a("        state [mixed], step [s], decimation [-], clipping limits [N*m], delay [-] and the plant input")
    a("        before it [N*m].")
    for x in ab:
        a(f"    u_start_{x}, u_end_{x}, filter_Phi_{x}, filter_Gamma0_{x}, filter_Gamma1_{x}, filter_C_{x}, filter_D_{x}, filter_x0_{x}")
        a(f"        Run {x}'s demand [N*m] and shaping filter [-], as those of :func:`cascade_outputs{n}`.")
        a(f"    corr_steps_{x}, corr_deltas_{x}, fast_{x}, slow_{x}, requested_{x}, buf_{x}, extremes_{x}")
        a(f"        Run {x}'s state corrections [-], [state units], outputs [mixed], request [N*m], delay line")
        a("        [N*m] and request range [N*m] (written), as those of that kernel.")
    a("")
    a("    Notes")
    a("    -----")
    a("    Each run's arithmetic is that of the one-run kernel, operation for operation: the plant update")
    a("    and outputs 0 and 1 are written as columns (``Phi[:, j] * z_j`` summed in the order j = 0, 1, ...)")
    a("    of fused multiply-adds on vectors (:mod:`drivenvh.solvers._simd`), which round each row as the")
    a("    contracted row sums of the one-run kernel do, so both runs' outputs are bit for bit those of two")
    a("    one-run calls. The recursion of one run is a chain of dependent multiply-adds; two independent")
    a("    chains in one loop fill the time each step waits for its own.")
    a('    """')
    a("    m = u_start_a.size")
    col = lambda name, j: "(" + ", ".join(f"{name}[{i}, {j}]" for i in r) + ")"
    for j in r:
        a(f"    P{j} = {col('Phi', j)}")
    a(f"    Bv = {col('Gamma0', 0)}")
    a(f"    Cv = {col('Gamma0', 1)}")
    a("    Sv = (" + ", ".join(f"Gamma1[{i}, 0] / step" for i in r) + ")")
    for j in r:
        a(f"    O{j} = (C[0, {j}], C[1, {j}])")
    a("    Dv, Ev = (D[0, 0], D[1, 0]), (D[0, 1], D[1, 1])")
    for i in range(2, 5):
        a("    " + ", ".join(f"o{i}{j}" for j in r) + f", d{i}, e{i} = "
          + ", ".join(f"C[{i}, {j}]" for j in r) + f", D[{i}, 0], D[{i}, 1]")
    a("    Za = (" + ", ".join(f"x0[{i}]" for i in r) + ")")
    a("    Zb = Za")
    for x in ab:
        a(f"    q00{x}, q01{x}, q10{x}, q11{x} = (filter_Phi_{x}[0, 0], filter_Phi_{x}[0, 1], filter_Phi_{x}[1, 0],")
        a(f"                          filter_Phi_{x}[1, 1])")
        a(f"    f0{x}, f1{x} = filter_Gamma0_{x}[0, 0], filter_Gamma0_{x}[1, 0]")
        a(f"    g0{x}, g1{x} = filter_Gamma1_{x}[0, 0] / step, filter_Gamma1_{x}[1, 0] / step")
        a(f"    h0{x}, h1{x}, hd{x} = filter_C_{x}[0], filter_C_{x}[1], filter_D_{x}")
        a(f"    w0{x}, w1{x} = filter_x0_{x}[0], filter_x0_{x}[1]")
        a(f"    filtered_{x} = not (hd{x} == 1.0 and h0{x} == 0.0 and h1{x} == 0.0)   # else the identity filter")
        a(f"    u{x} = ue{x} = r{x} = u_before")
        a(f"    nq{x} = corr_steps_{x}.size")
        a(f"    q{x} = 0")
        a(f"    low{x}, high{x} = math.inf, -math.inf")
    a("    nbuf = delay_steps + 1")
    a("    for i in range(nbuf):")
    for x in ab:
        a(f"        buf_{x}[0, i] = u_before")
        a(f"        buf_{x}[1, i] = u_before")
    a("    slot = 0")
    a("    count = 0")
    a("    row = 0")
    a("    for k in range(m + 1):")
    a("        if k < m:")
    for x in ab:
        a(f"            v{x}, ve{x} = u_start_{x}[k], u_end_{x}[k]")
        a(f"            if filtered_{x}:")
        a(f"                y = hd{x} * v{x} + h0{x} * w0{x} + h1{x} * w1{x}")
        a(f"                dv = ve{x} - v{x}")
        a(f"                w0{x}, w1{x} = (q00{x} * w0{x} + q01{x} * w1{x} + f0{x} * v{x} + g0{x} * dv,")
        a(f"                            q10{x} * w0{x} + q11{x} * w1{x} + f1{x} * v{x} + g1{x} * dv)")
        a(f"                v{x}, ve{x} = y, hd{x} * ve{x} + h0{x} * w0{x} + h1{x} * w1{x}")
        a(f"            low{x}, high{x} = min(low{x}, v{x}, ve{x}), max(high{x}, v{x}, ve{x})")
        a(f"            r{x}, re{x} = min(max(v{x}, lower), upper), min(max(ve{x}, lower), upper)")
    a("            if delay_steps > 0:")
    for x in ab:
        a(f"                buf_{x}[0, slot], buf_{x}[1, slot] = r{x}, re{x}")
    a("                slot = slot + 1 if slot + 1 < nbuf else 0   # next slot: written delay_steps steps ago")
    for x in ab:
        a(f"                u{x}, ue{x} = buf_{x}[0, slot], buf_{x}[1, slot]")
    a("            else:")
    for x in ab:
        a(f"                u{x}, ue{x} = r{x}, re{x}")
    for x in ab:
        a("        " + ", ".join(f"z{i}{x}" for i in r) + f" = Z{x}")
    for x in ab:
        F = f"F{x}"
        a(f"        {F} = vfma2(Dv, (u{x}, u{x}), Ev)")
        for j in r:
            a(f"        {F} = vfma2(O{j}, (z{j}{x}, z{j}{x}), {F})")
        a(f"        fast_{x}[0, k] = {F}[0]")
        a(f"        fast_{x}[1, k] = {F}[1]")
    a("        if count == 0:")
    for x in ab:
        for i in range(2, 5):
            terms = " + ".join(f"o{i}{j} * z{j}{x}" for j in r)
            a(f"            slow_{x}[{i - 2}, row] = d{i} * u{x} + e{i} + {terms}")
        a(f"            requested_{x}[row] = r{x}")
    a("            row += 1")
    a("        count += 1")
    a("        if count == every:")
    a("            count = 0")
    a("        if k == m:")
    a("            break")
    for x in ab:
        T = f"T{x}"
        a(f"        ds = ue{x} - u{x}")
        a(f"        {T} = vfma{n}(Bv, (" + ", ".join([f"u{x}"] * n) + "), Cv)")
        a(f"        {T} = vfma{n}(Sv, (" + ", ".join(["ds"] * n) + f"), {T})")
        for j in r:
            target = f"Z{x}" if j == n - 1 else T
            a(f"        {target} = vfma{n}(P{j}, (" + ", ".join([f"z{j}{x}"] * n) + f"), {T})")
    for x in ab:
        a(f"        while q{x} < nq{x} and corr_steps_{x}[q{x}] == k:   # sub-step input breaks (linear: superposed)")
        a("            " + ", ".join(f"z{i}{x}" for i in r) + f" = Z{x}")
        a(f"            Z{x} = (")
        for i in r:
            a(f"                z{i}{x} + corr_deltas_{x}[q{x}, {i}],")
        a("            )")
        a(f"            q{x} += 1")
    for x in ab:
        a(f"    extremes_{x}[0] = low{x}")
        a(f"    extremes_{x}[1] = high{x}")
    return "\n".join(L) + "\n"


HEADER = '''"""Unrolled cascade kernels (4 and 6 plant states): shaping filter -> clip -> delay -> plant; and the
two-run kernel of 4 states (two runs through one plant in one loop).

Out-parameters only (compiled ahead of time, :data:`drivenvh.solvers.compiled.EXPORTS`); the
Python entry points that allocate them are :func:`drivenvh.solvers.lti.cascade_outputs` and
:func:`drivenvh.solvers.lti.cascade_pair`.

GENERATED by tools/gen_cascade_kernels.py (`make generate`). Do not edit by hand: change the
generator and regenerate; tests/interface/test_generated.py fails when this file and the
generator's output differ.
"""

from __future__ import annotations

import math

from numba import njit

from drivenvh.solvers._simd import vfma2, vfma4


'''
TARGET = Path(__file__).resolve().parent.parent / "drivenvh" / "solvers" / "_cascade_generated.py"


def render() -> str:
    """The complete text of drivenvh/solvers/_cascade_generated.py."""
    return HEADER + kernel(4) + "\n\n" + kernel(6) + "\n\n" + pair_kernel(4)


if __name__ == "__main__":
    TARGET.write_text(render())
    print(f"wrote {TARGET}")
