"""Secondary path Ŝ(jω) from the linearised plant (the seed's eq. 34), tabulated over a band.

Channels: "point[:axis]" accelerometers (acceleration rows of C_acc, -ω² C H B) or
"strut_XX" axial strut forces ((k_b + jω c_b) C_strut H B). The plant measures e = d + G y
for actuator forces y; the seed's FXLMS convention is e = d - S y, so Ŝ = -G.
"""
from __future__ import annotations

import numpy as np

from davi.model.channels import UNIT_NAMES, parse_channel
from davi.model.linear import LinearPlant, frequency_response
from davi.model.params_base import ParameterError


def expand_channels(channels, sensor_names) -> list[str]:
    """Replace "*" by every accelerometer's vertical channel and check every name."""
    out = []
    for ch in channels:
        if ch == "*":
            out += [f"{n}:z" for n in sensor_names]
            continue
        try:
            kind, name, axis = parse_channel(ch, sensor_names)
        except ParameterError:   # controllers also accept "*"
            raise ParameterError(f"unknown sensor channel {ch!r}: use a point of {list(sensor_names)} with "
                             "optional :x/:y/:z, strut_FR/FL/RR/RL, or *") from None
        out.append(ch if kind == "strut" else f"{name}:{'xyz'[axis]}")
    if not out:
        raise ParameterError("the controller has no error sensors (empty channel list)")
    return out


def channel_response(lp: LinearPlant, channels, freq_hz, inputs: np.ndarray) -> np.ndarray:
    """(F, E, k) complex response of the channels to unit harmonic ``inputs`` (n, k)."""
    freq_hz = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    q = frequency_response(lp, freq_hz, inputs)                    # (F, n, k)
    w = 2 * np.pi * freq_hz
    rows, factors = [], []
    for ch in channels:
        kind, name, axis = parse_channel(ch, lp.sensor_names)
        if kind == "strut":
            rows.append(lp.C_strut[UNIT_NAMES.index(name)])
            factors.append(lp.strut_stiffness + 1j * w * lp.strut_damping)
        else:
            rows.append(lp.C_acc[3 * lp.sensor_names.index(name) + axis])
            factors.append(-(w ** 2) + 0j)
    c = np.array(rows)                                              # (E, n)
    return np.array(factors).T[:, :, None] * np.einsum("en,fnk->fek", c, q)


class SecondaryPath:
    """Ŝ(f) = -G(f) on a table over ``band_hz``, linearly interpolated (not recomputed per step)."""

    def __init__(self, lp: LinearPlant, channels, band_hz=(14.0, 20.0), points: int = 241):
        self.channels = list(channels)
        self.freq_hz = np.linspace(band_hz[0], band_hz[1], points)
        self.table = -channel_response(lp, self.channels, self.freq_hz, lp.B_act)   # (F, E, R)
        self._f0, self._df = self.freq_hz[0], self.freq_hz[1] - self.freq_hz[0]
        self._last = len(self.freq_hz) - 1

    def __call__(self, frequency_hz: float) -> np.ndarray:
        """(E, R) complex Ŝ at ``frequency_hz``; outside the table raises ValueError."""
        x = (frequency_hz - self._f0) / self._df
        if not 0.0 <= x <= self._last:
            raise ValueError(f"frequency {frequency_hz:.4f} Hz is outside the tabulated secondary path "
                             f"[{self.freq_hz[0]:g}, {self.freq_hz[-1]:g}] Hz (control.toml fxlms.band_hz)")
        i = min(int(x), self._last - 1)
        a = x - i
        return (1.0 - a) * self.table[i] + a * self.table[i + 1]
