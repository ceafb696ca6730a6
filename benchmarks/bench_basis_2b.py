"""Is the Craig-Bampton basis accurate at 2bΩ (28-40 Hz)? Full FE vs reduced free-free frequencies up to
``--f-max`` (default 45 Hz, a margin above 2 x 20 Hz), paired by order.

    python benchmarks/bench_basis_2b.py [--preset coarse|default] [--f-max 45]

Nothing is asserted; the numbers go into the issue note.
"""
from __future__ import annotations

import argparse

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--preset", default="coarse")
    ap.add_argument("--f-max", type=float, default=45.0)
    a = ap.parse_args()
    from davi.model import craig_bampton as cb
    from davi.model import fuselage as fz
    p = fz.load_fuselage_params(preset=a.preset)
    red = cb.reduce_fuselage(p, log=print)
    check = cb.craig_bampton_check(red, f_max_hz=a.f_max, log=print)
    print(f"preset {a.preset}: {p.n_eigen_modes} fixed-interface modes, elastic free-free modes below {a.f_max:g} Hz:")
    for f_full, f_red, err in zip(check["full_hz"], check["reduced_hz"], check["rel_error"]):
        band = " (2bΩ band)" if 28.0 <= f_full <= 40.0 else ""
        print(f"  full {f_full:7.3f} Hz  reduced {f_red:7.3f} Hz  error {100 * err:6.3f} %{band}")
    in_band = [e for f, e in zip(check["full_hz"], check["rel_error"]) if 25.0 <= f <= 45.0]
    print(f"max CB error {100 * check['max_rel_error']:.3f} %; in 25-45 Hz {100 * max(in_band, default=0):.3f} % "
          f"over {len(in_band)} modes")


if __name__ == "__main__":
    main()
