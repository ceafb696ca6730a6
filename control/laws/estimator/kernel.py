"""The arithmetic of :meth:`~davi.control.laws.estimator.block.EstimatorBlock.read` as one compiled kernel
(numba, davi.model.jit): the hub-load estimator's model over a block of P samples, its regression
rows, and the model's state at the block's end. The equations are those of control/laws/estimator/block.py;
the single-step loop (:meth:`~davi.control.laws.estimator.load_estimator.LoadEstimator.step`, numpy) takes the same
samples one at a time, and the tests hold the two to round-off.

The matrix products are ``np.dot`` (numba calls scipy's BLAS for them).
"""
from __future__ import annotations

import math

import numpy as np

from davi.model.jit import kernel

__all__ = ["normal_equations", "read_block", "relaxed_command", "tonal_commands"]


@kernel("f8(f8[::1], f8[::1], f8, f8[::1], i8, f8[::1], f8[:, ::1], f8[::1], f8[:, ::1], f8[::1], "
        "f8[:, :, ::1], c16[:, ::1], f8[:, :, :, ::1], f8[:, ::1], f8[:, :, ::1], "
        "f8[:, :, ::1], f8[:, :, ::1], c16[:, :, ::1], c16[:, ::1], f8[::1], c16[:, ::1], c16[::1], "
        "c16[::1], c16[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, :, ::1], c16[:, ::1], c16[:, ::1], "
        "c16[:, ::1], c16[:, ::1], f8[:, ::1], f8[::1], f8[::1])")
def read_block(phases, freqs, step, harmonics, n, v_prev, believed, force, rep_lag, rep_decay,
               yd_real, Z0, kern, X0, pw, q0, q1, res_hub, res_u, sign, free_yz, free_z,
               free_ez, free_powers, x_prev, errors, rows, in0, in1, powers, Z_out, X_out, force_out,
               v_out):
    """P = len(errors) samples of the estimator's model from its state (Z0, X0, the last unit inputs
    ``v_prev`` and force ``force``): into ``rows`` (P, E, columns) the regression rows (means of two
    samples, the first with ``x_prev``, which becomes the last sample's row), into ``Z_out``,
    ``X_out``, ``force_out``, ``v_out`` the state after the last sample, ``free_z`` advanced P
    samples in place. Returns the last sample's read phase. ``believed`` (P, R): the command the
    model believes in effect at each sample; ``yd_real`` (P, E, 2 m + 2 r): [Re yz ez^d, -Im yz ez^d,
    yr phi_r^d], d = 1 .. P; zero-size rigid (``X0``, ``pw``, ``q0``, ``q1``) and free-decay (``free_*``) arrays when the model has none."""
    P, E = errors.shape
    m, cols = Z0.shape
    nl, R, r2, nf, H = cols - 1, force.shape[0], X0.shape[0], free_z.shape[0], harmonics.shape[0]
    C = nl + R
    read = np.empty(P)
    for j in range(P):                                  # the reads: one integration step before each sample
        read[j] = phases[j] - 2.0 * math.pi * freqs[j] * step
    u = np.empty((P + 1, C))                            # [v_i, f_i], i = 0 .. P (i = 0: before the block)
    u[0, :nl] = v_prev
    for j in range(1, P + 1):
        for hi in range(H):
            c, s = math.cos(harmonics[hi] * read[j - 1]), math.sin(harmonics[hi] * read[j - 1])
            for k in range(n):
                u[j, 2 * n * hi + k] = c
                u[j, 2 * n * hi + n + k] = s
    for j in range(P + 1):                              # the amplifier replica: f = L b + (1 - a)^j f_0
        for c in range(R):
            acc = rep_decay[j] * force[c]
            for i in range(P):
                acc += rep_lag[j, i] * believed[i, c]
            u[j, nl + c] = acc
    zt = np.empty((cols, 2 * m + r2))                   # Re(yd Z) + yr phi_r^d X = [Re yd, -Im yd, yr phi_r^d] [Re Z; Im Z; X]
    for c in range(cols):                               # (that column vector per column c, as a row)
        for k in range(m):
            zt[c, k] = Z0[k, c].real
            zt[c, m + k] = Z0[k, c].imag
        for a in range(r2):
            zt[c, 2 * m + a] = X0[a, c]
    out = np.empty((P, E, cols))
    np.dot(yd_real[:P].reshape((P * E, 2 * m + r2)), zt.T, out.reshape((P * E, cols)))
    x0 = x_prev.copy()                                  # the previous sample's row
    ncol = x_prev.shape[1]
    rot = np.empty(H, dtype=np.complex128)
    fz = np.empty(nf, dtype=np.complex128)
    x = np.empty(ncol)
    for j in range(P):
        for f in range(nf):                             # conj of the free state at this sample
            fz[f] = free_z[f].conjugate() * free_powers[j, f]
        for hi in range(H):
            rot[hi] = complex(math.cos(harmonics[hi] * read[j]), math.sin(harmonics[hi] * read[j]))
        for e in range(E):
            o = out[j, e]
            for i in range(j + 2):                      # the inputs' kernel: the command's columns summed
                for c in range(nl):
                    o[c] += kern[j, i, e, c] * u[i, c]
                for c in range(nl, C):
                    o[nl] += kern[j, i, e, c] * u[i, c]
            for hi in range(H):                         # the left-out modes, quasi-static
                for k in range(n):
                    r = res_hub[hi, e, k] * rot[hi]
                    o[2 * n * hi + k] += r.real
                    o[2 * n * hi + n + k] += r.imag
                o[nl] += (res_u[hi, e] * rot[hi]).real
            for c in range(nl):
                x[c] = o[c] * sign[c]
            for f in range(nf):                         # Re(w a) for a = a + j b: the interleaved conj(w)
                w = free_yz[e, f] * fz[f]
                x[nl + 2 * f] = w.real
                x[nl + 2 * f + 1] = w.imag
            x[ncol - 2] = o[nl]
            x[ncol - 1] = errors[j, e]
            for c in range(ncol):                       # the mean of two samples
                rows[j, e, c] = 0.5 * (x[c] + x0[e, c])
                x0[e, c] = x[c]
    x_prev[:, :] = x0
    for f in range(nf):
        free_z[f] = free_z[f] * free_powers[P - 1, f].conjugate() * free_ez[f]
    w0 = np.zeros((m, C), dtype=np.complex128)          # the state at the block's end:
    w1 = np.zeros((m, C), dtype=np.complex128)          # sum_i<P ez^(P-1-i) u_i, sum_i>=1 ez^(P-i) u_i
    for i in range(P + 1):
        for k in range(m):
            if i < P:
                p0 = powers[P - 1 - i, k]
                for c in range(C):
                    w0[k, c] += p0 * u[i, c]
            if i >= 1:
                p1 = powers[P - i, k]
                for c in range(C):
                    w1[k, c] += p1 * u[i, c]
    for k in range(m):
        zp = powers[P, k]
        for c in range(cols):
            Z_out[k, c] = zp * Z0[k, c]
        for c in range(C):
            Z_out[k, min(c, nl)] += in0[k, c] * w0[k, c] + in1[k, c] * w1[k, c]
    for a in range(r2):                                 # ... and of the rigid-body block
        for c in range(cols):
            acc = 0.0
            for b in range(r2):
                acc += pw[P, a, b] * X0[b, c]
            X_out[a, c] = acc
        for c in range(C):
            acc = 0.0
            for i in range(P + 1):
                if i < P:
                    acc += q0[P - 1 - i, a, c] * u[i, c]
                if i >= 1:
                    acc += q1[P - i, a, c] * u[i, c]
            X_out[a, min(c, nl)] += acc
    force_out[:] = u[P, nl:]
    v_out[:] = u[P, :nl]
    return read[P - 1]


@kernel("Tuple((f8, b1))(f8[:, ::1], f8[:, ::1], f8[::1], f8[::1], f8, f8, f8[:, ::1], f8[::1])")
def normal_equations(rows, lam, beta, theta, decay, source_reg, work, target):
    """The estimate's update (control/laws/estimator/load_estimator.py) from the block's ``rows`` (N, n + 2: the
    regressors, the command's response, the error), in place: ``lam`` <- decay lam + Hᵀ H,
    ``beta`` <- decay beta + Hᵀ (e - ŷ_u); into ``target`` the solution of (lam + rho I) x =
    beta + rho theta, rho = source_reg tr(lam) / n (+1e-300), by Cholesky in ``work``. Returns
    (rho, solved): not solved when the matrix is not positive definite to round-off."""
    n = lam.shape[0]
    gram = np.dot(rows.T, rows)
    trace = 0.0
    for a in range(n):
        for b in range(n):
            lam[a, b] = decay * lam[a, b] + gram[a, b]
        beta[a] = decay * beta[a] + gram[a, n + 1] - gram[a, n]
        trace += lam[a, a]
    rho = source_reg * trace / n + 1e-300
    for a in range(n):                                  # L Lᵀ = lam + rho I, L in the lower triangle of work
        for b in range(a + 1):
            acc = lam[a, b] + (rho if a == b else 0.0)
            for c in range(b):
                acc -= work[a, c] * work[b, c]
            if a == b:
                if not acc > 0.0:
                    return rho, False
                work[a, a] = math.sqrt(acc)
            else:
                work[a, b] = acc / work[b, b]
    for a in range(n):                                  # L y = beta + rho theta
        acc = beta[a] + rho * theta[a]
        for c in range(a):
            acc -= work[a, c] * target[c]
        target[a] = acc / work[a, a]
    for a in range(n - 1, -1, -1):                      # Lᵀ x = y
        acc = target[a]
        for c in range(a + 1, n):
            acc -= work[c, a] * target[c]
        target[a] = acc / work[a, a]
    return rho, True


@kernel("UniTuple(f8, 2)(f8[::1], f8[::1], f8, f8[::1], i8, c16[:, :, ::1], c16[:, ::1])")
def relaxed_command(theta, target, gain, scale, n, maps, Y):
    """``theta`` <- theta + gain (target - theta) in place, and into ``Y`` (H, R) the commands
    Y_h = L_h F̂_h of the hub-load estimate it holds (F̂ = scale theta: Re, then Im, of each
    harmonic's n components; ``maps`` (H, R, n): L_h). Returns (max |F̂|, max |Y|)."""
    for a in range(theta.shape[0]):
        theta[a] += gain * (target[a] - theta[a])
    H, R = Y.shape
    big, top = 0.0, 0.0
    F = np.empty(n, dtype=np.complex128)
    for h in range(H):
        for i in range(n):
            k = 2 * n * h + i
            F[i] = complex(scale[k] * theta[k], scale[k + n] * theta[k + n])
            mag = abs(F[i])
            if mag > big or mag != mag:              # a NaN stays (max() would drop it)
                big = mag
        for r in range(R):
            acc = 0j
            for i in range(n):
                acc += maps[h, r, i] * F[i]
            Y[h, r] = acc
            mag = abs(acc)
            if mag > top or mag != mag:
                top = mag
    return big, top


@kernel("void(f8[::1], f8[::1], c16[:, :, ::1], f8[:, :, ::1])")
def tonal_commands(phases, harmonics, YY, out):
    """Into ``out`` (S, P, R): sum_h Re(YY[s, h, r] e^{j h phase_p}) for the phasors ``YY`` (S, H, R)."""
    S, H, R = YY.shape
    for p in range(phases.shape[0]):
        for s in range(S):
            for r in range(R):
                out[s, p, r] = 0.0
        for h in range(H):
            rot = complex(math.cos(harmonics[h] * phases[p]), math.sin(harmonics[h] * phases[p]))
            for s in range(S):
                for r in range(R):
                    out[s, p, r] += (YY[s, h, r] * rot).real
