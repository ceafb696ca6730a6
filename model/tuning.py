"""The leaf-spring tuning in flight: k_θ such that the isolated unit, preloaded at the tuning load
factor (``[sarib] tuning_load_factor``, 1 g by default), has its anti-resonance at ``antiresonance_hz``.

The preload rotates the arm (about 2.7° per g) and stiffens the hinge a little (sarib.geometric_stiffness);
the Exudyn unit rig (:mod:`unit_rig`) is solved at that load and k_θ corrected by Newton's method on
ω_a² = (k_t (k_b + k_lv) + ...) / den, which is linear in k_t, so two or three rig solves suffice.
"""
from __future__ import annotations

import functools
import math

from .params import Scenario
from .sarib import hinge_inertia, tuned_leaf_stiffness

TOLERANCE_HZ = 1e-4      # Hz (the rig resolves ~1e-5 Hz)


def flight_tuned_leaf_stiffness(s: Scenario) -> float:
    """k_θ [N m/rad] of the plant: the closed form for tuning_load_factor = 0, else the loaded rig's."""
    if s.sarib.tuning_load_factor == 0.0:
        return tuned_leaf_stiffness(s.sarib)
    return _rig_tuned(s)


@functools.lru_cache(maxsize=16)
def _rig_tuned(s: Scenario) -> float:
    from .unit_rig import rig_antiresonance
    p = s.sarib
    n = p.tuning_load_factor
    k = tuned_leaf_stiffness(p)
    i_p, first = hinge_inertia(p)
    k_b, k_lv, a = p.strut_stiffness, p.leaf_translation_stiffness[1], p.strut_arm
    slope = (k_b + k_lv) / (i_p * (k_b + k_lv) - first * k_b * a)     # d(ω²)/d(k_t) of the closed form
    target = 2 * math.pi * p.antiresonance_hz
    for _ in range(8):
        f = rig_antiresonance(s, k, n)["model_hz"]
        if abs(f - p.antiresonance_hz) < TOLERANCE_HZ:
            return k
        k += (target ** 2 - (2 * math.pi * f) ** 2) / slope
        if k <= 0:
            break
    raise ValueError(f"sarib: antiresonance_hz = {p.antiresonance_hz} Hz cannot be reached at "
                     f"tuning_load_factor = {n:g} with a positive leaf stiffness (last k_theta = {k:.4g} N m/rad)")
