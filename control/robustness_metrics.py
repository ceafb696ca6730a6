"""Per-sample figures of the robustness study: the runaway criterion and the phase error of the nominal Ŝ.

**Runaway** (``diverged`` in the summary). A run of a perturbed aircraft is a runaway when

- it stopped on divergence (the engine or the controller's guard stopped it: ``status`` not
  "completed"), or
- in some second of the run (windows of ``WINDOW_S`` = 1 s, sliding by ``BLOCK_S`` = 0.1 s) the
  commanded force sits at the force limit -- the largest actuator's commanded amplitude (Σ_h |Y_hr|
  over the controlled harmonics, the quantity ``[fxlms] force_limit`` bounds) is at
  ``AT_LIMIT_LEVEL`` = 99 % of the limit or more on more than ``AT_LIMIT_SHARE`` = half of the
  window's controller samples -- while the global RMS acceleration over that second is above the
  passive run's of the same aircraft over the same second.

A controller driven against its limit by a wrong Ŝ (projected gradient: the weights turn on the
limit's circle instead of growing) never trips the divergence guard, yet adds vibration: a runaway
held by the limit. A controller at its limit that still reduces the vibration is force-limited, not
a runaway. Any second of the run, not only the last: on the sweep the loop runs away where the
phase error of the nominal Ŝ passes 90° (near the 17 Hz modes for a light cabin) and comes back
off the limit once bΩ has left that band, still far above passive (measured: 13x passive at 10 s
on a -2.1 t cabin, the force back at 260 N). The parts are kept as their own figures:
``stopped``, ``at_force_limit`` (some second at the limit), ``worse_than_passive`` (the run's
global change > 0) and ``last_second`` (the criterion on the run's last second alone).

**Phase error of the nominal Ŝ** against the aircraft's true path S at bΩ over the run's band (the
table frequencies of ``[fxlms] band_hz`` inside the bΩ range the load case sweeps). The mean FXLMS
update is Y ← Y + μ Ŝᴴ (d - S Y): it converges for a small enough μ iff every non-zero eigenvalue
of Ŝᴴ S has a positive real part, i.e. |arg λ| < 90° (the known delays K(ω) of Ŝ = K S are common
scalars and cancel from the phase). The observer (control/laws/observer/phasor.py) and the estimator
(control/laws/estimator/load_estimator.py) command Y = L F with
S L ≈ S Ŝ⁺ on the range: per eigenvalue ν of S Ŝ⁺ its estimate moves by the factor 1 - g ν, stable
for |1 - g ν| < 1 (the docstring's g/γ < 2 cos θ, with ν = e^{-jθ}/γ). The phase error of a sample
is the largest |arg λ| over the eigenvalues and the band [deg]; ``margin_deg`` is the largest the
law tolerates for that eigenvalue: 90° for FXLMS, arccos(g |ν| / 2) for the observer (82.8° at
g = 1/4, |ν| = 1; g the nominal gain 1 / observer_time_constant_periods, before its schedule) and
the estimator (g = estimator_gain, 85.7° at 0.15);
``beyond_margin_hz`` the width of the band where the phase error exceeds its margin.
Both are quasi-static criteria: lightly damped modes within the adaptation bandwidth move the
measured limit a few degrees (data/control.toml: -85° / +95° for controller 1 at 17 Hz).

A phase beyond the margin on a weak direction of Ŝ (small |λ| against the normalisation ‖Ŝ‖²)
grows slowly, and a sweep crosses a bad band in a few seconds: how far the loop can run away is
the **growth** [Np], the largest integral over a stretch of the run of the averaged loop's growth
rate at bΩ(t) (per update ln|1 - μ_eff λ / 2| for FXLMS, ln|1 - g ν| per period for the
observer, at the largest eigenvalue). e^growth is the amplification of the runaway direction
before bΩ leaves the band (on a tone it grows without end). Measured on the tone of the fastest
predicted growth of a -2.1 t cabin with no force or amplifier limit (benchmarks/bench_scale.py
growth): within 3 % of the FXLMS's growth at μ/8; at the study's μ the loop grows 15 % (seats) and
33 % (fittings) slower than predicted: the growth, ~1.3-1.5 /s, nears the decay rate of the 16-18 Hz
modes (ζω ≈ 2 /s) and the plant is no longer quasi-static.
"""
from __future__ import annotations

import numpy as np

WINDOW_S = 1.0
BLOCK_S = 0.1
AT_LIMIT_LEVEL = 0.99
AT_LIMIT_SHARE = 0.5
FXLMS_MARGIN_DEG = 90.0
HUB_LOAD_LAWS = ("observer", "estimator")   # Y = L F̂ with a relaxed hub-load estimate: the margin cos θ > g |ν| / 2


def command_amplitude(res, n_actuators: int) -> tuple[np.ndarray, np.ndarray]:
    """(times (K,), amplitude (K,) [N]): the largest actuator's commanded Σ_h |Y_hr| at the controller
    samples (from the FXLMS weights, harmonic-major w_r0, w_r1 pairs). Without weights in the result
    (another law): the delivered force's largest |f| over the last bΩ period, on the result's steps."""
    w = np.asarray(res.controller_state)
    if w.ndim == 2 and len(w) and w.shape[1] % (2 * n_actuators) == 0:
        h = w.shape[1] // (2 * n_actuators)
        amp = np.hypot(*np.moveaxis(w.reshape(len(w), h, n_actuators, 2), 3, 0)).sum(axis=1)
        return np.asarray(res.controller_time), amp.max(axis=1)
    t, f = res.time, np.abs(res.actuator_force).max(axis=1)
    period = 1.0 / max(float(np.min(res.frequency_hz)), 1e-9)
    n = max(int(round(period / max(t[1] - t[0], 1e-12))), 1)
    pad = np.concatenate([np.zeros(n - 1), f])
    return t, np.lib.stride_tricks.sliding_window_view(pad, n).max(axis=1)


def global_rms(res, t0: float, t1: float) -> float:
    """Global RMS acceleration over t0 < t <= t1 (as control/metrics.zone_rms: every point, all three axes)."""
    sel = (res.time > t0) & (res.time <= t1)
    a = res.sensor_acc[sel]
    return float(np.sqrt(np.mean(np.sum(a * a, axis=2)))) if len(a) else float("nan")


def blocks(res, passive, force_limit: float | None, block: float = BLOCK_S) -> dict:
    """The run ``res`` in blocks of ``block`` seconds (ending at each multiple of it up to the run's
    end): per block the share of controller samples whose commanded amplitude is at
    ``AT_LIMIT_LEVEL`` x ``force_limit`` or more, that amplitude's maximum [N], and the global mean
    square acceleration [m²/s⁴] of ``res`` and of the passive run ``passive`` (same aircraft)."""
    t1 = float(res.time[-1])
    ends = block * np.arange(1, int(np.floor(t1 / block + 1e-9)) + 1)
    t, amp = command_amplitude(res, np.asarray(res.actuator_force).shape[1])
    out = {"block_s": block, "t_end": [], "at_limit_share": [], "amplitude_max_n": [], "mean_square": [],
           "passive_mean_square": []}
    g = lambda x: float(f"{x:.7g}")       # 7 digits: the JSON of 200 samples stays a few MB
    for e in ends:
        sel = (t > e - block) & (t <= e)
        out["t_end"].append(round(float(e), 9))
        out["at_limit_share"].append(g(np.mean(amp[sel] >= AT_LIMIT_LEVEL * force_limit))
                                     if force_limit and sel.any() else 0.0)
        out["amplitude_max_n"].append(g(amp[sel].max()) if sel.any() else 0.0)
        out["mean_square"].append(g(global_rms(res, e - block, e) ** 2))
        out["passive_mean_square"].append(g(global_rms(passive, e - block, e) ** 2))
    return out


def windows(b: dict, window: float = WINDOW_S) -> dict[str, np.ndarray]:
    """Sliding windows of ``window`` seconds over the blocks of :func:`blocks` (one per block end from
    ``window`` on): their at-limit share, global RMS and the passive run's."""
    n = max(int(round(window / b["block_s"])), 1)
    share, ms, ps = (np.asarray(b[k], dtype=float) for k in ("at_limit_share", "mean_square", "passive_mean_square"))
    if len(share) < n:
        n = len(share)
    if n == 0:
        return {"t_end": np.zeros(0), "at_limit_share": np.zeros(0), "rms": np.zeros(0), "passive_rms": np.zeros(0)}
    mean = lambda x: np.convolve(x, np.ones(n) / n, mode="valid")
    return {"t_end": np.asarray(b["t_end"])[n - 1:], "at_limit_share": mean(share), "rms": np.sqrt(mean(ms)),
            "passive_rms": np.sqrt(mean(ps))}


def runaway_parts(entry: dict) -> dict:
    """The criterion's parts for one controlled run's saved figures (see the module docstring):
    ``stopped``, ``at_force_limit`` (a window at the limit), ``worse_than_passive`` (the run's global
    change > 0), ``runaway_window`` (a window at the limit above passive; its end time or None),
    ``diverged``, and ``last_second`` (the same test on the run's last second alone)."""
    stopped = entry["status"] != "completed"
    b = entry.get("blocks")
    w = windows(b) if b else None
    at = w["at_limit_share"] > AT_LIMIT_SHARE if w else np.zeros(0, bool)
    bad = at & (w["rms"] > w["passive_rms"]) if w else np.zeros(0, bool)
    change = entry.get("global_change_pct")
    return {"stopped": stopped, "at_force_limit": bool(at.any()),
            "worse_than_passive": stopped or (change is not None and change > 0.0),
            "runaway_window": float(w["t_end"][np.argmax(bad)]) if bad.any() else None,
            "last_second": bool(bad[-1]) if len(bad) else False,
            "diverged": stopped or bool(bad.any())}


def nonzero_eigs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The non-zero eigenvalues of a b (= those of b a): of the smaller of the two products."""
    m = a @ b if a.shape[0] <= b.shape[0] else b @ a
    return np.linalg.eigvals(m)


def path_figures(s_true: np.ndarray, s_hat: np.ndarray, algorithm: str = "fxlms", gain: float = 0.25,
                 mu_eff=None) -> dict[str, np.ndarray]:
    """Per frequency of the tables ``s_true``, ``s_hat`` (F, E, R) (module docstring): the phase
    error [deg] (largest |arg λ|), the law's margin for that eigenvalue [deg], and the natural log of the averaged loop's
    largest growth factor per update -- FXLMS: ln|1 - μ_eff λ / 2| per controller sample (``mu_eff``
    (F,); the factor 1/2 of the real error's demodulation: μ = 2 / (τ N) gives τ periods at λ = 1),
    observer and estimator (``HUB_LOAD_LAWS``, g their gain per period): ln|1 - g ν| per period of bΩ;
    > 0: the loop runs away at that frequency."""
    F = len(s_true)
    phase, margin, growth = np.zeros(F), np.full(F, FXLMS_MARGIN_DEG), np.zeros(F)
    mu_eff = np.zeros(F) if mu_eff is None else np.broadcast_to(np.asarray(mu_eff, dtype=float), (F,))
    for i, (s, sh) in enumerate(zip(s_true, s_hat)):
        if algorithm in HUB_LOAD_LAWS:
            lam = nonzero_eigs(s, np.linalg.pinv(sh))
            growth[i] = float(np.log(np.abs(1.0 - gain * lam)).max())
        else:
            lam = nonzero_eigs(sh.conj().T, s)
            growth[i] = float(np.log(np.abs(1.0 - 0.5 * mu_eff[i] * lam)).max())
        k = int(np.argmax(np.abs(np.angle(lam))))
        phase[i] = float(np.degrees(np.abs(np.angle(lam[k]))))
        if algorithm in HUB_LOAD_LAWS:      # the margin of that eigenvalue: cos θ > g |ν| / 2
            margin[i] = float(np.degrees(np.arccos(np.clip(gain * np.abs(lam[k]) / 2, -1, 1))))
    return {"phase_error_deg": phase, "margin_deg": margin, "log_growth": growth}


def largest_growth(t: np.ndarray, f_t: np.ndarray, freq: np.ndarray, rate: np.ndarray) -> float:
    """The largest growth [Np] the averaged loop can build along the run: the largest sum of
    rate(bΩ(t)) dt over a stretch of time (``rate`` [1/s] tabulated at ``freq``; bΩ(t) = ``f_t``),
    0 when the loop is stable all along. e^growth is the amplification of its runaway direction."""
    r = np.interp(f_t, freq, rate) if len(freq) > 1 else np.full(len(t), rate[0])
    dt = np.diff(t, prepend=t[0])
    best = run = 0.0
    for x in r * dt:                   # the largest-sum stretch (Kadane)
        run = max(0.0, run + x)
        best = max(best, run)
    return float(best)
