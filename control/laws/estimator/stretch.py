"""The linear engine and the hub-load estimator between two tachometer pulses, in one compiled call.

Between two pulses the tachometer's estimate extrapolates the last two (control/laws/common/reference.py), so
the estimated phase of every sample is known in advance and bΩ is constant. The engine's blocks of
one estimator update each (model/engine_block.py, control/laws/estimator/block.py) then follow each other
without anything the interpreter has to decide: :func:`stretch_blocks` takes them in a row, each as
the Python path takes it (:meth:`LinearEngine._loop`'s ``block``, the step logic's checks and logs, the
readings' noise and the sensor and coil faults as its ``fault_tables`` give them,
the adapter's ``commands_ahead`` / ``read_ahead``, the estimator's read and update), by calling the
same compiled kernels (the engine's :func:`~davi.model.engine_block.modal_block`, the amplifier's
:func:`~davi.model.actuator.coil_voltages` and :func:`~davi.model.actuator.unlimited_currents`, the
estimator's :func:`~davi.control.laws.estimator.kernel.read_block`, ``normal_equations``,
``relaxed_command``, ``tonal_commands``). The same numbers as the Python path up to round-off
(tests/control/test_estimator_stretch.py); about 0.15-0.2 s less of a 10 s run's 0.4-0.55 s.

Where anything would take another turn the kernel stops: before the block where an accelerometer
or the amplifier would leave its limits (the Python path takes it and says what happened); after the
normal equations of an update whose matrix is not positive definite (the estimator finishes that
update in Python, :meth:`LoadEstimator.finish_update`); after the update whose estimate passes its
bound, with the value to report. Only the configuration it covers is taken this way (:func:`eligible`:
one harmonic, one integration step per sample, no computation delay, no band-pass, the tachometer
reference); everything else, and the samples around each pulse, take the Python path.
"""
from __future__ import annotations

import math

import numpy as np

from davi.control.laws.estimator.load_estimator import WARM_UP_PERIODS as WARM_UP, LoadEstimator
from davi.control.laws.common.reference import TachometerReference
from davi.control.laws.estimator.kernel import normal_equations, read_block, relaxed_command, tonal_commands
from davi.model.actuator import coil_voltages, unlimited_currents
from davi.model.engine_block import modal_block
from davi.model.jit import kernel
from davi.model.step_logic import ACC_LIMIT

__all__ = ["DIVERGED", "DONE", "FINISH", "REDO", "Stretches", "eligible", "stretch_blocks"]

# stretch_blocks' codes: all blocks taken; block b not taken; block b taken, its estimate beyond its bound;
# block b taken but for its update after the normal equations
DONE, REDO, DIVERGED, FINISH = 0, 1, 2, 3
MAX_BLOCKS = 32       # blocks looked ahead at most (a tachometer pulse every 6-8 blocks of 8 ms at bΩ = 15-19 Hz)

_SIGNATURE = (
    "Tuple((i8, i8, f8, f8, f8, i8))("
    # the stretch: estimated phases and bΩ, blocks, first engine step
    "f8[::1], f8[::1], i8, i8, "
    # the engine's block tables, its hub part of the channels, the channels' count, its state
    "f8[:, :, ::1], f8[:, :, ::1], f8[:, :, :, ::1], c16[:, ::1], c16[:, ::1], c16[:, ::1], "
    "f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, ::1], i8, "
    # the readings' noise, the rows from which a channel reads 0 and a coil delivers no force
    "f8[:, ::1], i8[::1], i8[::1], c16[::1], f8[::1], f8[::1], "
    # the amplifier: on, tables, force constant, current, R, L, h, K_s, supply and current limits
    "b1, f8[:, ::1], f8[::1], f8, f8[::1], f8, f8, f8, f8, f8, f8, "
    # the estimator's block tables
    "f8[:, ::1], f8[::1], f8[:, :, ::1], f8[:, :, :, ::1], f8[:, :, ::1], f8[:, :, ::1], f8[:, :, ::1], "
    "c16[:, ::1], c16[:, ::1], c16[:, ::1], c16[:, ::1], c16[:, ::1], c16[::1], f8[::1], f8[::1], i8, f8, "
    # its state
    "c16[:, ::1], f8[:, ::1], f8[::1], f8[::1], f8[:, ::1], c16[::1], f8[:, :, ::1], f8[:, ::1], f8[::1], "
    "f8[::1], f8[:, ::1], f8[::1], c16[:, ::1], c16[:, :, ::1], c16[:, :, ::1], c16[:, :, :, ::1], "
    "c16[:, :, :, ::1], c16[:, ::1], b1, f8[::1], f8[::1], c16[:, :, :, ::1], f8[::1], "
    # its parameters: elapsed periods, sample period, memory, source_reg, gains, warm-up, bound, limit, path error
    "f8, f8, f8, f8, f8, f8, f8, f8, f8, f8, c16, "
    # the logs
    "f8[:, ::1], f8[:, ::1], f8[:, ::1], f8[:, ::1], c16[:, :, ::1])")


@kernel(_SIGNATURE)
def stretch_blocks(ph, fr, n_blocks, k0,
                   yd_re, yd_im, ekern, epowers, eg0, eg1, eyr_pw, epw, eq0, eq1, e_hub, n_ch, noise, dead, coil_dead,
                   z, x, u_last,
                   amp, a_gain, a_decay, kf, current, resistance, inductance, h, back_emf, v_supply, i_limit,
                   rep_lag, rep_decay, yd_real, kern, pw, q0, q1, in0, in1, powers, free_yz, free_powers, free_ez,
                   sign, harmonics, n, step,
                   Z, X, force, v, x_prev, free_z, rows, lam, beta, theta, work, target, Y, YY, res_hub,
                   res_hub_u, res_act_u, res_u, has_res, due, believed, maps_u, scale,
                   elapsed, sample_period, memory, source_reg, gain, start_gain, start_periods, warm_up,
                   max_source, force_limit, path_error,
                   F_out, C_out, V_out, S_out, Y_out):
    """``n_blocks`` estimator updates of P = len(rows) samples each, from the engine's step ``k0``.

    ``ph``, ``fr`` (P n_blocks + 1,): the estimated phase and bΩ of each sample, [0] the one whose
    command ``due`` is made (the last update's). The engine's tables are those of
    :class:`~davi.model.engine_block.BlockSignals`, ``e_hub`` (T, n_ch + R) the hub load's part of
    its channels and the coils' velocities, ``noise`` (P n_blocks + 1, n_ch) what the measurement adds
    to the channels read before each sample's step and after the last, ``dead`` (n_ch,) the sample from
    which a channel reads 0 and ``coil_dead`` (R,) the one from which a coil delivers no force (the step
    logic's ``fault_tables``: as its single steps apply them); the estimator's those of
    :class:`~davi.control.laws.estimator.block.EstimatorBlock` with its state (updated in place); for the
    update of each block (past the warm-up), at the bΩ of its last sample: ``maps_u`` (B, H, R, n) the
    command maps, ``res_hub_u`` (B, H, E, n) and ``res_act_u`` (B, H, E, R) the left-out modes' gains. Into the logs, per sample: delivered forces ``F_out``, commands
    ``C_out``, coil voltages ``V_out``, the channels read ``S_out``; per block the command ``Y_out``
    before its update. Returns (blocks taken, code, value, elapsed periods, read phase, updates):
    code DONE, REDO (block ``blocks taken`` not taken, nothing of it changed), DIVERGED (the last
    block taken, its estimate ``value`` beyond ``max_source``) or FINISH (the last block taken up to
    its normal equations, not positive definite: ``value`` is their rho, LoadEstimator.finish_update
    takes the rest)."""
    P, E, ncol = rows.shape
    R, m, H = u_last.shape[0], z.shape[0], Y.shape[0]
    forces = np.empty((P + 1, R))                       # the engine's block: f_0 .. f_P
    S = np.empty((P + 1, n_ch + R))
    z_end, x_end = np.empty_like(z), np.empty_like(x)
    commands = np.empty((P, R))
    both = np.empty((2, P - 1, R))                     # the commands and beliefs of the samples before the update
    peek = np.empty((2, 1, R))                         # ... and of the update's own sample
    currents = np.empty((P, R))
    voltage = np.empty((P, R))
    velocity = np.empty((P, R))
    read_believed = np.empty((P, R))
    errors = np.empty((P, E))
    Z_out, X_out = np.empty_like(Z), np.empty_like(X)
    force_out, v_out = np.empty_like(force), np.empty_like(v)
    flat = rows.reshape((P * E, ncol))
    read_phase = 0.0
    updates = 0
    for b in range(n_blocks):
        s0, kk = P * b, k0 + P * b
        periods = P * fr[s0 + P] * sample_period       # the update's, at the bΩ of its sample
        # the commands: the due one, then the P - 1 before the next update (estimator_block.commands)
        commands[0] = due
        read_believed[0] = believed
        tonal_commands(ph[s0 + 1:s0 + P], harmonics, YY, both)
        commands[1:] = both[0]
        read_believed[1:] = both[1]
        # the engine: delivered forces, channels before each step and after the last (engine_linear's block)
        if amp:
            unlimited_currents(a_gain, a_decay, commands, kf, current, currents)
            for j in range(P):
                for r in range(R):
                    forces[j + 1, r] = kf * currents[j, r]
        else:
            forces[1:] = commands
        for r in range(R):                              # the dead coils (CoilFaults.apply)
            for j in range(max(coil_dead[r] - s0 - 1, 0), P):
                forces[j + 1, r] = 0.0
        forces[0] = u_last
        modal_block(yd_re, yd_im, ekern, epowers, eg0, eg1, eyr_pw, epw, eq0, eq1, z, x, forces, S, z_end, x_end)
        for j in range(P + 1):
            for c in range(n_ch + R):
                S[j, c] += e_hub[kk + j, c]
        for j in range(P + 1):                          # the readings (Measurement.read)
            for c in range(n_ch):
                S[j, c] = 0.0 if s0 + j >= dead[c] else S[j, c] + noise[s0 + j, c]
        for j in range(P + 1):                          # the step logic's bounds (NaN fails them too)
            for c in range(n_ch):
                if not abs(S[j, c]) <= ACC_LIMIT:
                    return b, REDO, 0.0, elapsed, read_phase, updates
        if amp:
            velocity[:, :] = S[:P, n_ch:]
            if not coil_voltages(currents, current, velocity, resistance, inductance, h, back_emf, v_supply,
                                 i_limit, voltage):
                return b, REDO, 0.0, elapsed, read_phase, updates
        # taken: the engine's and the amplifier's state, the logs
        z[:] = z_end
        x[:] = x_end
        u_last[:] = forces[P]
        F_out[s0:s0 + P] = forces[1:]
        C_out[s0:s0 + P] = commands
        S_out[s0:s0 + P + 1] = S[:, :n_ch]              # [s0 + P]: the next block's first, or the last read
        if amp:
            current[:] = currents[P - 1]
            V_out[s0:s0 + P] = voltage
        Y_out[b] = Y
        # the estimator reads the block's errors and the next update's (estimator_block.read)
        errors[:, :] = S[1:, :n_ch]
        read_phase = read_block(ph[s0 + 1:s0 + P + 1], fr[s0 + 1:s0 + P + 1], step, harmonics, n, v, read_believed, force,
                                rep_lag, rep_decay, yd_real, Z, kern, X, pw, q0, q1, res_hub, res_u, sign,
                                free_yz, free_z, free_ez, free_powers, x_prev, errors, rows, in0, in1, powers,
                                Z_out, X_out, force_out, v_out)
        Z[:, :] = Z_out
        X[:, :] = X_out
        force[:] = force_out
        v[:] = v_out
        # ... and updates (LoadEstimator._update)
        rho, solved = normal_equations(flat, lam, beta, theta, math.exp(-periods / memory), source_reg, work, target)
        elapsed += periods
        if elapsed >= warm_up:
            if not solved:                              # not positive definite to round-off: LU, in Python
                return b + 1, FINISH, rho, elapsed, read_phase, updates
            g = gain if start_gain < 0.0 else gain + (start_gain - gain) * math.exp(-elapsed / start_periods)
            big, top = relaxed_command(theta, target, 1.0 - (1.0 - g) ** periods, scale, n, maps_u[b], Y)
            if not big < max_source:
                return b + 1, DIVERGED, big, elapsed, read_phase, updates
            if top > force_limit:                       # one harmonic: onto the circle (project_amplitude_sum)
                for r in range(R):
                    mag = abs(Y[0, r])
                    if mag > force_limit:
                        Y[0, r] = Y[0, r] * (max(mag - (mag - force_limit), 0.0) / mag)
            for hi in range(H):
                for r in range(R):
                    YY[0, hi, r] = Y[hi, r]
                    YY[1, hi, r] = path_error * Y[hi, r]
            if has_res:
                res_hub[:, :, :] = res_hub_u[b]
                for hi in range(H):
                    for e in range(E):
                        acc = 0j
                        for r in range(R):
                            acc += res_act_u[b, hi, e, r] * YY[1, hi, r]
                        res_u[hi, e] = acc
            updates += 1
        # the next block's due command (LoadEstimator._command at the peek)
        tonal_commands(ph[s0 + P:s0 + P + 1], harmonics, YY, peek)
        due[:] = peek[0, 0]
        believed[:] = peek[1, 0]
    return n_blocks, DONE, 0.0, elapsed, read_phase, updates


def eligible(controller) -> bool:
    """Whether :class:`Stretches` can take ``controller``'s blocks (the module docstring's configuration)."""
    law = controller.law
    return (isinstance(law, LoadEstimator) and isinstance(controller.reference, TachometerReference)
            and controller.m == 1 and controller.delay == 0 and len(law.harmonics) == 1
            and law.steps == 1 and law._filter is None and not law._queue)


class Stretches:
    """The stretches of one run of an :class:`~davi.control.laws.estimator.controller.EstimatorController`
    (module docstring): :meth:`__call__` takes up to ``MAX_BLOCKS`` whole estimator updates at once,
    tachometer pulses among them included."""

    def __init__(self, controller, plant):
        self.controller, self.plant = controller, plant
        self.P = controller.law.update_samples

    def __call__(self, first: int, limit: int, grid):
        """The blocks from the grid's sample ``first`` (the one whose command is due), at most ``limit``
        samples on: a :class:`~davi.model.engine_block.Stretch`, or None (nothing taken: the Python
        path goes on)."""
        ctl, est, P = self.controller, self.controller.law, self.P
        pending, ref = ctl._pending, ctl.reference
        most = min((limit - 1) // P, MAX_BLOCKS)
        if not (most >= 1 and ctl._on and est._due is not None and est._count == 0 and est._block is not None
                and pending is not None and pending[0] == grid[0][first] and pending[1] is not None
                and ref.tachometer._prev is not None and ref.estimator._before is not None):
            return None
        checkpoint = ref.checkpoint()
        ph, fr, ops = self._estimates(first, most, grid, pending[1])
        run = self._kernel(first, ph, fr, len(ops)) if ops else None
        if run is None or run[0] < len(ops):         # the reference as far as the blocks taken
            ref.restore(checkpoint)
            for op in ops[:0 if run is None else run[0]]:
                self._replay(op, grid)
        if run is None:
            return None
        taken, code, value, steps, logs, state = run
        failure = None
        if code == FINISH:                           # the last update's rest, and its command, in Python
            f = float(fr[steps])
            try:
                est.finish_update(f, lambda: ctl.paths_at(f), P * f * est.sample_period, value, False)
                est._due = est._command(float(ph[steps]))
            except Exception as exc:                 # noqa: BLE001 - as the Python path's read_ahead reports it
                failure = exc
        elif code == DIVERGED:
            failure = est.source_diverged(value)
        times = grid[0]
        ctl._pending = (times[first + steps], (float(ph[steps]), float(fr[steps])))
        ctl._on = True
        ctl._ahead = (True, times[first + steps - P:first + steps])
        ctl.log_t.extend(times[first:first + steps])
        for Y in logs[4][:taken]:                    # the command before each block's update
            ctl.log_w.extend([est.as_weights(Y)] * P)
        out = self.plant.stretch(steps, logs, state)
        ctl._held = out.commands[-1]
        out.failure = failure
        return out

    def _estimates(self, first: int, most: int, grid, due: tuple):
        """The reference's (phase, bΩ) estimates (ph, fr) of the samples from ``first`` (its ``due`` one)
        over up to ``most`` blocks, the reference stepped as the Python path steps it: in one go over
        the blocks without a pulse (``TachometerReference.ahead``), sample by sample over those with
        one. Also, per block, what it did (:meth:`_replay`)."""
        ref, P = self.controller.reference, self.P
        times, true_phase, true_freq = grid
        ph, fr = np.empty(P * most + 1), np.empty(P * most + 1)
        ph[0], fr[0] = due
        ops, b = [], 0
        while b < most:
            lo = first + P * b + 1                   # the block's first sample
            hi = lo + P * (most - b)
            quiet = ref.quiet_samples(times[lo:hi], true_phase[lo:hi]) // P      # whole blocks without a pulse
            if quiet:
                n = P * quiet
                ph[P * b + 1:P * b + n + 1], fr[P * b + 1:P * b + n + 1] = ref.estimator.extrapolated(
                    np.asarray(times[lo:lo + n]))
                ops += [("quiet", lo + P * (i + 1) - 1) for i in range(quiet)]
                self._replay(ops[-1], grid)
                b += quiet
                continue
            for j in range(P):                       # a pulse in the block: one sample at a time
                estimate = ref(times[lo + j], true_phase[lo + j], true_freq[lo + j])
                if estimate is None:                 # (not once it has two pulses)
                    return ph, fr, ops
                ph[P * b + 1 + j], fr[P * b + 1 + j] = estimate
            ops.append(("samples", lo))
            b += 1
        return ph, fr, ops

    def _replay(self, op: tuple, grid) -> None:
        """One block's reference steps again, as :meth:`_estimates` took them."""
        ref, (times, true_phase, true_freq) = self.controller.reference, grid
        if op[0] == "quiet":                         # what TachometerReference.ahead leaves
            ref.tachometer.quiet(times[op[1]], [true_phase[op[1]]])
            return
        for k in range(op[1], op[1] + self.P):
            ref(times[k], true_phase[k], true_freq[k])

    def _update_tables(self, fr: np.ndarray, blocks: int):
        """Per update of the ``blocks`` (past the warm-up, at the bΩ of its last sample): the command
        maps (B, H, R, n), the left-out modes' gains (B, H, E, n), (B, H, E, R), as the estimator's
        own updates would find them; and the estimator's residual state after each (the state itself
        back as it was: the kernel applies them)."""
        ctl, est, P = self.controller, self.controller.law, self.P
        H, R, E, n = len(est.harmonics), est.n_actuators, est.n_sensors, est.n_sources
        maps = np.zeros((blocks, H, R, n), dtype=complex)
        res_hub, res_act = np.zeros((blocks, H, E, n), dtype=complex), np.zeros((blocks, H, E, R), dtype=complex)
        saved = est.residual_state()
        states, elapsed, has_res = [], est._elapsed, est.model.residual is not None
        state, last = saved, None                    # (the residual state, its bΩ) after the last update
        for b in range(blocks):
            f = float(fr[P * b + P])
            elapsed += P * f * est.sample_period
            if elapsed >= WARM_UP:
                if f == last:                        # the same bΩ as the update before: the same tables
                    maps[b], res_hub[b], res_act[b] = maps[b - 1], res_hub[b - 1], res_act[b - 1]
                else:
                    if est._maps[0] != f:            # the estimator's own memo of them (a function of bΩ)
                        est._maps = (f, est.command_maps(lambda: ctl.paths_at(f)))
                    maps[b] = est._maps[1]
                    if has_res:
                        est.residual_gains(f)
                        res_hub[b], res_act[b] = est._res_hub, est._res_act
                        state = est.residual_state()
                    last = f
            states.append(state)
        est.restore_residual(saved)
        return maps, res_hub, res_act, states, saved

    def _kernel(self, first: int, ph: np.ndarray, fr: np.ndarray, blocks: int):
        """:func:`stretch_blocks` on the estimator's and the plant's state: (blocks taken, code, value,
        steps, the logs, the plant's state after them), or None when not one was taken."""
        ctl, est, P = self.controller, self.controller.law, self.P
        blk, model, plant = est._block, est.model, self.plant
        n, R = P * blocks, est.n_actuators
        maps, res_hub, res_act, states, saved = self._update_tables(fr, blocks)
        logs = (np.empty((n, R)), np.empty((n, R)), np.empty((n, R)), np.empty((n + 1, len(ctl.channels))),
                np.empty((blocks,) + est._Y.shape, dtype=complex))
        state = plant.state()
        faults = plant.faults(first - 1, n + 1)      # the grid rows of the channels read, from the due sample's step
        X = est._X if est._X is not None else blk.X0
        due, believed = est._due.copy(), np.array(est._believed, dtype=float)
        limit = est.force_limit if est.force_limit is not None else math.inf
        start_gain = est.start_gain if est.start_gain is not None else -1.0
        taken, code, value, elapsed, read_phase, updates = stretch_blocks(
            ph, fr, blocks, first - 1, *plant.tables, plant.e_hub, plant.n_channels, *faults, *state,
            *blk.replica, blk.yd_real, blk.kernel, *blk.rigid_tables, blk.in0, blk.in1, blk.powers, blk.free_yz,
            blk.free_powers, est._free_ez, est._sign, est._h, est.n_sources, model.step_size,
            est._Z, X, est._force, est._v, est._x_prev, est._free_z, est._rows, est._lam, est._beta, est._theta,
            *est._cholesky, est._Y, est._YY, est._res_hub, res_hub, res_act, est._res_u, model.residual is not None,
            due, believed, maps, est._scale,
            est._elapsed, est.sample_period, est.memory, est.source_reg, est.gain, start_gain, est.start_periods,
            WARM_UP, est.max_source, limit, est.path_error, *logs)
        applied = taken if code in (DONE, REDO) else taken - 1        # the updates the kernel finished
        est.restore_residual(states[applied - 1] if applied > 0 else saved)
        if not taken:
            return None
        est._elapsed, est._phase, est._count = elapsed, read_phase, 0
        est.blocks += updates
        est._weights = None
        est._due = due if code in (DONE, REDO) else None      # FINISH: made after the update, DIVERGED: none
        est._believed = believed
        est._ahead = (1, None)
        return taken, code, value, P * taken, logs, state
