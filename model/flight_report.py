"""``davi-model equilibrium``: the static figures of the loaded aircraft, a load-factor sweep, its plot."""
from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from .build import UNIT_NAMES, Plant

BAND_HZ = (14.0, 20.0)


def _rotation(plant: Plant, node) -> np.ndarray:
    exu = plant.exu
    return np.asarray(plant.mbs.GetNodeOutput(node, exu.OutputVariableType.RotationMatrix,
                                              configuration=exu.ConfigurationType.Current)).reshape(3, 3)


def _point(plant: Plant, body, local) -> np.ndarray:
    exu = plant.exu
    return np.asarray(plant.mbs.GetObjectOutputBody(body, exu.OutputVariableType.Position, list(map(float, local)),
                                                    configuration=exu.ConfigurationType.Current))


def _fitting_force_on_fuselage(plant: Plant, unit, a_fus: np.ndarray, a_arm: np.ndarray) -> np.ndarray:
    """(3,) force [N] of the fitting spring on the fuselage pad, fuselage axes.

    Exudyn gives the spring's force in its intrinsic joint frame (the unit frame turned by the
    mid-rotation between pad and arm), acting on marker 0, the pad (checked: the four add up to the suspension load).
    """
    rel = Rotation.from_matrix(a_fus.T @ a_arm).as_rotvec()
    a_mid = a_fus @ Rotation.from_rotvec(0.5 * rel).as_matrix()
    local = np.asarray(plant.mbs.GetObjectOutput(unit.fitting, plant.exu.OutputVariableType.ForceLocal))
    return a_fus.T @ (a_mid @ unit.geometry.frame @ local)


def static_figures(plant: Plant, lp=None) -> dict:
    """The issue's JSON object for the plant's load factor (see the davi-model docstring)."""
    from .checks import transmissibility
    from .equilibrium import at_rest
    from .linear import linearize
    from .unit_rig import isolated_unit_antiresonance
    eq = plant.equilibrium
    exu = plant.exu
    at_rest(plant.mbs, exu, eq.q0, ("Current",))
    a_fus = _rotation(plant, plant.fuselage.node_rigid)
    p_fus = np.asarray(plant.mbs.GetNodeOutput(plant.fuselage.node_rigid, exu.OutputVariableType.Position,
                                               configuration=exu.ConfigurationType.Current))
    fitting, rotation, drop = {}, {}, {}
    for u in plant.units:
        g = u.geometry
        a_arm = _rotation(plant, u.node)
        fitting[u.name] = _fitting_force_on_fuselage(plant, u, a_fus, a_arm).tolist()
        rotation[u.name] = float(np.degrees(Rotation.from_matrix(a_fus.T @ a_arm).as_rotvec() @ g.e_t))
        bob = a_fus.T @ (_point(plant, u.body, g.bob - g.com) - _point(plant, u.body, g.pivot - g.com))
        drop[u.name] = float(-(bob[2] - (g.bob - g.pivot)[2]))
    mgb = a_fus.T @ (_point(plant, plant.gearbox_body, [0, 0, 0]) - p_fus) - plant.gearbox_com
    lp = lp if lp is not None else linearize(plant)
    tr = transmissibility(lp, np.linspace(*BAND_HZ, 601))
    unit = isolated_unit_antiresonance(plant.scenario, plant.k_theta, eq.load_factor)
    return {
        "load_factor": eq.load_factor, "total_mass_kg": eq.total_mass_kg, "thrust_n": eq.thrust_n,
        "trim_angle_deg": eq.trim_angle_deg, "suspended_mass_kg": eq.suspended_mass_kg,
        "fitting_force_on_fuselage_n": fitting,
        "strut_axial_force_n": dict(zip(UNIT_NAMES, map(float, eq.strut_force_n))),
        "arm_rotation_deg": rotation, "bob_drop_m": drop, "mgb_displacement_m": mgb.tolist(),
        "antiresonance_hz": unit["model"], "notch_hz": tr["notch_hz"],
        "antiresonance_closed_form_hz": unit["analytic"], "k_theta": plant.k_theta,
        "support_reaction": {"force_n": eq.support_reaction[:3].tolist(), "moment_n_m": eq.support_reaction[3:].tolist()},
        "thrust_direction": eq.thrust_direction.tolist(), "static_solve_time_s": eq.solve_time_s,
        "newton_iterations": eq.iterations, **_travel_figures(plant),
    }


def format_figures(r: dict) -> str:
    lines = [f"Static equilibrium at load factor n = {r['load_factor']:g}",
             f"  total mass {r['total_mass_kg']:.1f} kg, thrust {r['thrust_n'] / 1e3:.3f} kN, trim angle "
             f"{r['trim_angle_deg']:.3f} deg (forward), suspended mass {r['suspended_mass_kg']:.1f} kg",
             f"  support reaction at the solution: {np.abs(r['support_reaction']['force_n']).max():.2g} N, "
             f"{np.abs(r['support_reaction']['moment_n_m']).max():.2g} N m (switched off afterwards); "
             f"static solve {r['static_solve_time_s']:.2f} s",
             "  unit  fitting force on fuselage [kN] (x, y, z)   strut [kN]  arm rot. [deg]  bob drop [mm]"]
    for u in UNIT_NAMES:
        f = np.array(r["fitting_force_on_fuselage_n"][u]) / 1e3
        lines.append(f"  {u:4s}  ({f[0]:7.3f}, {f[1]:7.3f}, {f[2]:7.3f})        {r['strut_axial_force_n'][u] / 1e3:8.3f}"
                     f"  {r['arm_rotation_deg'][u]:12.3f}  {1e3 * r['bob_drop_m'][u]:12.2f}")
    d = 1e3 * np.array(r["mgb_displacement_m"])
    lines += [f"  MGB displacement (fuselage axes) [mm]: ({d[0]:.3f}, {d[1]:.3f}, {d[2]:.3f})",
              f"  isolated unit anti-resonance {r['antiresonance_hz']:.4f} Hz (closed form {r['antiresonance_closed_form_hz']:.4f} Hz), "
              f"passive notch {r['notch_hz']:.3f} Hz"]
    if "coil_travel_from_installed_m" in r:
        t = r["coil_travel_from_installed_m"]
        lines.append(f"  coil travel from the 1 g installed position [mm]: " + ", ".join(f"{u} {1e3 * t[u]:+.2f}" for u in t)
                     + f"; {100 * r['stroke_used_static']:.0f} % of the stroke ±{1e3 * r['stroke_m']:.0f} mm, "
                     f"{100 * r['clearance_used_static']:.0f} % of the stop clearance ±{1e3 * r['stop_clearance_m']:.0f} mm")
    return "\n".join(lines)


def _travel_figures(plant: Plant) -> dict:
    """The static coil travel from the 1 g installed position and the share of stroke and clearance it uses."""
    info = plant.installed
    if info is None:
        return {}
    return {"coil_travel_from_installed_m": dict(zip(UNIT_NAMES, map(float, info.static_offset_m))),
            "stroke_m": info.stroke_m, "stop_clearance_m": info.clearance_m,
            "stroke_used_static": info.as_dict(UNIT_NAMES)["stroke_used_static"],
            "clearance_used_static": info.as_dict(UNIT_NAMES)["clearance_used_static"]}


def format_sweep(rows: list[dict]) -> str:
    lines = ["   n    notch [Hz]  anti-res. [Hz]  strut FR/RR [kN]   arm rot. FR [deg]  bob drop FR [mm]"]
    for r in rows:
        lines.append(f"  {r['load_factor']:4.2f}  {r['notch_hz']:9.3f}  {r['antiresonance_hz']:13.4f}  "
                     f"{r['strut_axial_force_n']['FR'] / 1e3:7.2f} / {r['strut_axial_force_n']['RR'] / 1e3:6.2f}"
                     f"  {r['arm_rotation_deg']['FR']:16.3f}  {1e3 * r['bob_drop_m']['FR']:16.2f}")
    return "\n".join(lines)


def plot_sweep(rows: list[dict], path, target_hz: float) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = [r["load_factor"] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(n, [r["notch_hz"] for r in rows], "o-", label="passive notch, whole aircraft")
    ax.plot(n, [r["antiresonance_hz"] for r in rows], "s-", label="isolated unit anti-resonance")
    ax.axhline(target_hz, color="k", ls="--", lw=0.8, label=f"bΩ = {target_hz:g} Hz")
    ax.set_xlabel("load factor n")
    ax.set_ylabel("frequency [Hz]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("notch and anti-resonance against load factor")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
