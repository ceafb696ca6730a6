"""How each as-built part moves the modes and the notch (issue 8): the plant with the hub lumped into the
MGB and single-spring struts, with the hub/mast body only, with the strut bodies only, and with both (the
default), each tuned to 17 Hz at 1 g as the plant is; against the closed-form estimates of
``model/asbuilt.py`` (hub rocking and yaw, strut spin) and ``sarib.geometric_stiffness`` (the preloaded
pinned strut on the arm).

    python benchmarks/bench_asbuilt.py [--preset default|coarse]

Numbers go in the issue notes; nothing here is asserted.
"""
from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np

VARIANTS = {"lumped hub, spring struts": (False, False), "hub/mast body": (True, False),
            "strut bodies": (False, True), "both (default)": (True, True)}


def variant(s, hub: bool, struts: bool):
    return dataclasses.replace(s, gearbox=dataclasses.replace(s.gearbox, hub_body=hub),
                               sarib=dataclasses.replace(s.sarib, strut_bodies=struts))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="default")
    a = ap.parse_args()
    from davi.model.asbuilt import hub_rocking_hz, hub_yaw_hz, strut_spin_hz
    from davi.model.build import build
    from davi.model.checks import transmissibility
    from davi.model.linear import linearize
    from davi.model.modes import eigen, part_slices
    from davi.model.params import load_scenario
    from davi.model.sarib import geometric_stiffness, strut_lateral_stiffness
    from davi.model.unit_rig import rig_antiresonance
    base = load_scenario(a.preset)
    freqs, k_ref = {}, None
    for name, (hub, struts) in VARIANTS.items():
        s = variant(base, hub, struts)
        plant = build(s, log=lambda m: None)
        lp = linearize(plant)
        m = eigen(lp)
        f = m.frequencies_hz
        tr = transmissibility(lp, np.linspace(16.0, 18.0, 801))
        k_ref = plant.k_theta if k_ref is None else k_ref
        rig_ref = rig_antiresonance(s, k_ref, 1.0)       # this variant's unit at the lumped model's k_theta
        print(f"\n== {name}: {lp.n} coordinates, k_theta {plant.k_theta:.1f} N m/rad "
              f"({plant.k_theta - k_ref:+.1f} vs the first), unit at the first's k_theta {rig_ref['model_hz']:.4f} Hz, "
              f"notch {tr['notch_hz']:.3f} Hz, six zero modes: {int(np.sum(np.abs(f) < 1.0))}")
        p = s.sarib
        k_geo = geometric_stiffness(p, rig_ref["strut_tension_n"], rig_ref["arm_rotation_rad"], 1.0)
        print(f"   strut at the arm: lateral {strut_lateral_stiffness(p, rig_ref['strut_tension_n']):.4g} N/m, "
              f"hinge k_geo {k_geo:.1f} N m/rad at 1 g (tension {rig_ref['strut_tension_n']:.0f} N, arm "
              f"{math.degrees(rig_ref['arm_rotation_rad']):.2f} deg)")
        parts = part_slices(plant)
        shares = {}
        for i in range(len(f)):
            v = m.shapes[:, i]
            e = {k: float(v[sl] @ lp.M[sl, sl] @ v[sl]) for k, sl in parts.items()}
            shares[i] = {k: x / sum(e.values()) for k, x in e.items()}
        if hub:
            pads = [u.geometry.pivot for u in plant.units]
            radius = float(np.mean([np.hypot(q[0] - s.gearbox.axis_x, q[1]) for q in pads]))
            for label, est in (("hub rocking (pitch)", hub_rocking_hz(s)), ("MGB + hub yaw", hub_yaw_hz(s, radius))):
                near = [i for i in range(len(f)) if 0.6 * est < f[i] < 1.4 * est and shares[i].get("hub", 0) > 0.3]
                best = min(near, key=lambda i: abs(f[i] - est)) if near else None
                print(f"   {label}: estimate {est:.2f} Hz, model " +
                      (f"{f[best]:.2f} Hz ({100 * (f[best] / est - 1):+.1f} %, hub {100 * shares[best]['hub']:.0f} %)"
                       if best is not None else "none found"))
        if struts:
            est = strut_spin_hz(p)
            spin = [i for i in range(len(f)) if shares[i].get("strut FR", 0) > 0.5]
            print(f"   strut FR spin: estimate {est:.2f} Hz, model " +
                  ", ".join(f"{f[i]:.2f} Hz" for i in spin[:3]))
        freqs[name] = f[(f > 1.0) & (f < 60.0)]
    ref = freqs[next(iter(VARIANTS))]
    print("\nelastic modes below 60 Hz [Hz], each variant against the first (matched in order)")
    print("  ".join(f"{k[:22]:>22s}" for k in freqs))
    for j in range(max(len(v) for v in freqs.values())):
        print("  ".join(f"{(v[j] if j < len(v) else float('nan')):>14.3f} ({(v[j] - ref[j]) if j < min(len(v), len(ref)) else float('nan'):+6.3f})"
                        for v in freqs.values()))


if __name__ == "__main__":
    main()
