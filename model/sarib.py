"""One SARIB/DAVI suspension unit: geometry, inertia, the analytic anti-resonance and its tuning.

Planar model of the isolated unit (base = fuselage blocked, MGB translating vertically by x):
the flapper arm (with the bob at its tip) hinges at the fitting point P about the tangential
axis e_t, its rotation θ lifts the strut point A = P + a e_r by aθ and the bob by R a θ;
u is the vertical translation of the arm at P (fitting compliance). Springs:

    strut  k_b (x - u - aθ)²/2,  leaf spring  k_lv (x - u)²/2 + k_θ θ²/2,  fitting  k_f u²/2

The force on the base is k_f u. Its zero (the anti-resonance) is the zero of the cofactor of
the dynamic stiffness from x to u; with I_P and S the arm+bob inertia and first moment about
the hinge axis:

    ω_a² = (k_θ (k_b + k_lv) + k_lv k_b a²) / (I_P (k_b + k_lv) - S k_b a)

independent of the MGB mass and of k_f. For point masses and k_lv = 0 this is the classical
DAVI result ω_a² = k / (m R (R - 1)) with k = k_θ / a².
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .params import SaribParams
from .params_base import ParameterError

ARM_WIDTH = 0.06   # m, arm bar cross-section side (inertia about its own axis, drawing)


def bob_side(p: SaribParams) -> float:
    """Side of the bob-mass cube [m] (steel-magnet density ≈ 7800 kg/m³)."""
    return (p.bob_mass / 7800.0) ** (1.0 / 3.0)


def hinge_inertia(p: SaribParams) -> tuple[float, float]:
    """(I_P [kg m²], S [kg m]) of arm + bob about the hinge axis through P.

    Arm: uniform bar of length L = R a from P; bob: cube of side s at the tip.
    """
    length = p.lever_ratio * p.strut_arm
    s = bob_side(p)
    i_p = (p.arm_mass * (length ** 2 / 3.0 + ARM_WIDTH ** 2 / 12.0)
           + p.bob_mass * (length ** 2 + s ** 2 / 6.0))
    first_moment = p.arm_mass * length / 2.0 + p.bob_mass * length
    return i_p, first_moment


def parallel_hinge_stiffness(p: SaribParams) -> float:
    """What resists the arm's rotation beside the leaf spring [N m/rad]: the fitting's hinge stiffness, and
    for a strut body its lower rod end, which twists with the arm against the strut (``rod_end_torsion_stiffness``)."""
    return p.hinge_stiffness + (p.rod_end_torsion_stiffness if p.strut_bodies else 0.0)


def _zero_w2(k_t: float, p: SaribParams, a: float, i_p: float, s: float) -> float:
    """ω_a² = (k_t (k_b + k_lv) + k_lv k_b a²) / (I_P (k_b + k_lv) - S k_b a) (the module docstring).

    A strut body's mass drops out: axially rigid between its rod ends, it moves by the mean of the arm's and
    the MGB's ends, and that coupling cancels in the zero (the rig at 1.7, 20 and 50 kg: within 0.2 mHz)."""
    k_b, k_lv = p.strut_stiffness, p.leaf_translation_stiffness[1]
    num = k_t * (k_b + k_lv) + k_lv * k_b * a * a
    den = i_p * (k_b + k_lv) - s * k_b * a
    if den <= 0:
        raise ParameterError("sarib: the lever gives no anti-resonance (I_P (k_b + k_lv) <= S k_b a); "
                             "increase lever_ratio above 1")
    return num / den


def antiresonance_hz(p: SaribParams, k_theta: float) -> float:
    """Analytic anti-resonance [Hz] of the isolated unit for leaf-spring rotational stiffness k_theta."""
    i_p, s = hinge_inertia(p)
    return math.sqrt(_zero_w2(k_theta + parallel_hinge_stiffness(p), p, p.strut_arm, i_p, s)) / (2 * math.pi)


def loaded_antiresonance_hz(p: SaribParams, k_theta: float, strut_tension: float, arm_rotation: float,
                            load_factor: float) -> float:
    """Closed form of the unit at a static preload: :func:`antiresonance_hz` about the rotated arm.

    At the static arm rotation θ₀ (positive with the bob moving down) the strut, vertical in the MGB's
    frame, acts at the lever a cos θ₀ and the bob's first moment seen vertically is S cos θ₀; the hinge
    gains :func:`geometric_stiffness`. ``strut_tension`` [N] and ``arm_rotation`` [rad] come from the
    static solution (e.g. the Exudyn rig); gravity is ``load_factor`` g.
    """
    c = math.cos(arm_rotation)
    i_p, s = hinge_inertia(p)
    k_t = k_theta + parallel_hinge_stiffness(p) + geometric_stiffness(p, strut_tension, arm_rotation, load_factor)
    return math.sqrt(_zero_w2(k_t, p, p.strut_arm * c, i_p, s * c)) / (2 * math.pi)


def geometric_stiffness(p: SaribParams, strut_tension: float, arm_rotation: float, load_factor: float) -> float:
    """Hinge stiffness [N m/rad] the preload adds about the rotated arm,
    k_geo = (n g S - a F) sin θ₀ + k_s a² sin² θ₀.

    The strut tension F pulls the strut point A = P + a (cos θ e_r - sin θ e_z) along e_z, a moment
    -a F cos θ about e_t whose slope stiffens the hinge by -a F sin θ₀ (θ₀ < 0 when the strut lifts A);
    the arm's weight n g m at its first moment S gives n g S sin θ₀; and A now moves radially by
    -a sin θ₀ δθ against the strut's lateral stiffness k_s. All three vanish unloaded.

    k_s: a strut body pinned on its rod ends (``strut_bodies``) is a pendulum under its tension, k_s =
    F / L + 2 k_rod / L² (the geometric stiffness of the preloaded pinned strut plus the rod ends' torsion);
    a single-spring strut has its shear k_s = strut_shear_ratio k_b.
    """
    from .unit_rig import STANDARD_GRAVITY
    _, s = hinge_inertia(p)
    sin0 = math.sin(arm_rotation)
    shear = strut_lateral_stiffness(p, strut_tension)
    return (load_factor * STANDARD_GRAVITY * s - p.strut_arm * strut_tension) * sin0 + shear * (p.strut_arm * sin0) ** 2


def strut_lateral_stiffness(p: SaribParams, strut_tension: float) -> float:
    """Lateral stiffness [N/m] of the strut at the arm (see :func:`geometric_stiffness`)."""
    if p.strut_bodies:
        length = p.strut_length
        return strut_tension / length + 2.0 * p.rod_end_torsion_stiffness / length ** 2
    return p.strut_shear_ratio * p.strut_stiffness


def tuned_leaf_stiffness(p: SaribParams) -> float:
    """k_θ [N m/rad] that puts the analytic anti-resonance at ``p.antiresonance_hz``."""
    i_p, s = hinge_inertia(p)
    k_b, k_lv, a = p.strut_stiffness, p.leaf_translation_stiffness[1], p.strut_arm
    w2 = (2 * math.pi * p.antiresonance_hz) ** 2
    k_t = (w2 * (i_p * (k_b + k_lv) - s * k_b * a) - k_lv * k_b * a * a) / (k_b + k_lv)
    k_theta = k_t - parallel_hinge_stiffness(p)
    if k_theta <= 0:
        raise ParameterError(f"sarib: antiresonance_hz = {p.antiresonance_hz} cannot be reached with "
                         f"positive leaf stiffness (needed k_theta = {k_theta:.4g} N m/rad); lower "
                         "leaf_translation_stiffness[1] or hinge_stiffness")
    return k_theta


@dataclass(frozen=True)
class UnitGeometry:
    """Global geometry of one unit [m]; e_r radial (outward), e_t hinge axis, e_z up."""
    name: str
    pivot: np.ndarray          # P (3,), on the fitting pad top face
    e_r: np.ndarray
    e_t: np.ndarray
    strut_point: np.ndarray    # A = P + a e_r (strut lower end, on the arm)
    strut_top: np.ndarray      # A + strut_length e_z (strut upper end, on the MGB)
    bob: np.ndarray            # bob centre P + R a e_r
    com: np.ndarray            # arm + bob centre of mass
    frame: np.ndarray          # (3, 3) columns e_r, e_t, e_z (joint frame)


def unit_geometry(name: str, pad_center: np.ndarray, axis_x: float, p: SaribParams) -> UnitGeometry:
    """Lay out a unit on its fitting pad, the arm pointing away from the rotor axis (x = axis_x, y = 0)."""
    pivot = np.asarray(pad_center, dtype=float)
    radial = np.array([pivot[0] - axis_x, pivot[1], 0.0])
    if np.linalg.norm(radial) < 1e-6:
        raise ParameterError(f"sarib {name}: fitting pad lies on the rotor axis")
    e_r = radial / np.linalg.norm(radial)
    e_z = np.array([0.0, 0.0, 1.0])
    e_t = np.cross(e_z, e_r)
    length = p.lever_ratio * p.strut_arm
    strut_point = pivot + p.strut_arm * e_r
    bob = pivot + length * e_r
    com_dist = (p.arm_mass * length / 2 + p.bob_mass * length) / (p.arm_mass + p.bob_mass)
    return UnitGeometry(name, pivot, e_r, e_t, strut_point, strut_point + p.strut_length * e_z,
                        bob, pivot + com_dist * e_r, np.column_stack([e_r, e_t, e_z]))


def unit_inertia_at_com(p: SaribParams, g: UnitGeometry) -> np.ndarray:
    """(3, 3) global inertia tensor [kg m²] of arm + bob about their common centre of mass."""
    length = p.lever_ratio * p.strut_arm
    s = bob_side(p)
    d_arm = length / 2 - np.dot(g.com - g.pivot, g.e_r)
    d_bob = length - np.dot(g.com - g.pivot, g.e_r)
    w2 = ARM_WIDTH ** 2
    j_arm = p.arm_mass * np.diag([w2 / 6, (length ** 2 + w2) / 12, (length ** 2 + w2) / 12])
    j_bob = p.bob_mass * s * s / 6 * np.eye(3)
    steiner = np.diag([0.0, 1.0, 1.0]) * (p.arm_mass * d_arm ** 2 + p.bob_mass * d_bob ** 2)
    j_local = j_arm + j_bob + steiner
    return g.frame @ j_local @ g.frame.T


def joint_stiffness(p: SaribParams, k_theta: float) -> dict[str, np.ndarray]:
    """6x6 stiffness matrices in the unit's joint frame (e_r, e_t, e_z) [N/m, N m/rad]."""
    k_b = p.strut_stiffness
    shear = p.strut_shear_ratio * k_b
    kf_t, kf_r = p.fitting_stiffness
    kl_h, kl_v = p.leaf_translation_stiffness
    kl_r = p.leaf_rotation_stiffness
    return {
        # pin-ended strut: axial stiffness plus a little rod-end shear, no rotational stiffness
        "strut": np.diag([shear, shear, k_b, 0.0, 0.0, 0.0]),
        "fitting": np.diag([kf_t, kf_t, kf_t, kf_r, p.hinge_stiffness, kf_r]),
        "leaf": np.diag([kl_h, kl_h, kl_v, kl_r, k_theta, kl_r]),
    }


def proportional_damping(k: np.ndarray, ratio: float, freq_hz: float) -> np.ndarray:
    """Stiffness-proportional damping D = (2 ξ / ω) K giving ratio ξ at freq_hz."""
    return k * (2.0 * ratio / (2.0 * math.pi * freq_hz))
