"""Secondary path Ŝ(jω) from the linearised plant (the seed's eq. 34), tabulated over a band per harmonic.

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


_RESPONSES: dict = {}       # the last few (plant, frequencies, inputs) -> q: the bounds ask for the same ones
_PERSIST = {"on": False}    # True: a response this process computes is also read from / written to the cache


def persist_responses(on: bool = True) -> None:
    """From now on (in this process and the processes it forks), a frequency response not yet in
    memory is looked up in the on-disk cache ($DAVI_CACHE, entry ``frequency-response``, keyed by
    the plant's matrices, the inputs and the frequencies) and stored there once computed. For a
    study's nominal plant, whose few responses every command recomputes; not for many perturbed
    plants (each would leave its own entries)."""
    _PERSIST["on"] = on


def _response(lp: LinearPlant, freq_hz: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    key = (id(lp), freq_hz.tobytes(), id(inputs), inputs.shape)
    if key not in _RESPONSES:
        if len(_RESPONSES) >= 8:
            _RESPONSES.pop(next(iter(_RESPONSES)))
        q = _cached_response(lp, freq_hz, inputs) if _PERSIST["on"] else frequency_response(lp, freq_hz, inputs)
        _RESPONSES[key] = (lp, inputs, q)   # lp, inputs: keep the ids alive
    return _RESPONSES[key][2]


def _stderr(message: str) -> None:
    import sys
    print(message, file=sys.stderr, flush=True)


def _cached_response(lp: LinearPlant, freq_hz: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    """:func:`frequency_response` through the on-disk cache (the same arrays, bit for bit)."""
    import hashlib
    from davi.model.cache import get_or_compute, source_files

    def digest(*arrays) -> str:
        h = hashlib.sha256()
        for a in arrays:
            a = np.ascontiguousarray(a)
            h.update(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
        return h.hexdigest()
    inputs_key = {"plant": digest(lp.M, lp.K, lp.D), "inputs": digest(inputs), "freq_hz": digest(freq_hz)}
    entry = get_or_compute("frequency-response", inputs_key, source_files("davi.model.linear"),
                           lambda: {"q": frequency_response(lp, freq_hz, inputs)}, log=_stderr)
    return entry["q"]


def channel_response(lp: LinearPlant, channels, freq_hz, inputs: np.ndarray) -> np.ndarray:
    """(F, E, k) complex response of the channels to unit harmonic ``inputs`` (n, k)."""
    freq_hz = np.atleast_1d(np.asarray(freq_hz, dtype=float))
    q = _response(lp, freq_hz, inputs)                             # (F, n, k)
    w = 2 * np.pi * freq_hz
    rows, kinds = channel_rows(lp, channels)
    factors = [lp.strut_stiffness + 1j * w * lp.strut_damping if k == "strut" else -(w ** 2) + 0j for k in kinds]
    return np.array(factors).T[:, :, None] * (rows @ q)          # (F, E, k); a BLAS product, not einsum


def channel_rows(lp: LinearPlant, channels) -> tuple[np.ndarray, list[str]]:
    """(rows (E, n), kinds): each channel's row of C_strut (kind "strut": the strut's axial
    displacement; force = k_b x + c_b ẋ) or C_acc (kind "acc": that coordinate's q̈)."""
    rows, kinds = [], []
    for ch in channels:
        kind, name, axis = parse_channel(ch, lp.sensor_names)
        if kind == "strut":
            rows.append(lp.C_strut[UNIT_NAMES.index(name)])
        else:
            rows.append(lp.C_acc[3 * lp.sensor_names.index(name) + axis])
        kinds.append("strut" if kind == "strut" else "acc")
    return np.array(rows), kinds


class SecondaryPath:
    """Ŝ(f) = -G(h f) for each controlled harmonic h on a table over h x ``band_hz``, linearly interpolated.

    Indexed by bΩ = f [Hz] (not recomputed per step). ``table`` is harmonic 1's (F, E, R) table,
    ``tables[h]`` harmonic h's. :meth:`scaled` gives the controller's model of it (delays, errors).
    """

    def __init__(self, lp: LinearPlant, channels, band_hz=(14.0, 20.0), points: int = 241, harmonics=(1,),
                 actuator_lag=None):
        self.channels = list(channels)
        self.freq_hz = np.linspace(band_hz[0], band_hz[1], points)
        self.tables = {int(h): -channel_response(lp, self.channels, h * self.freq_hz, lp.B_act) for h in harmonics}
        if actuator_lag is not None:     # delivered / commanded force (the amplifier's current loop), at h x bΩ
            self.tables = {h: t * np.asarray(actuator_lag(h * self.freq_hz))[:, None, None] for h, t in self.tables.items()}
        self._f0, self._df = self.freq_hz[0], self.freq_hz[1] - self.freq_hz[0]
        self._last = len(self.freq_hz) - 1

    @classmethod
    def from_tables(cls, channels, freq_hz, tables: dict) -> "SecondaryPath":
        """A path from given tables {h: (F, E, R)} over the bΩ grid ``freq_hz`` (uniform), e.g. a synthetic plant."""
        out = object.__new__(cls)
        out.channels, out.freq_hz = list(channels), np.asarray(freq_hz, dtype=float)
        out.tables = {int(h): np.asarray(t, dtype=complex) for h, t in tables.items()}
        out._f0, out._df = out.freq_hz[0], out.freq_hz[1] - out.freq_hz[0]
        out._last = len(out.freq_hz) - 1
        return out

    @property
    def table(self) -> np.ndarray:
        return self.tables[min(self.tables)]

    @property
    def harmonics(self) -> tuple:
        return tuple(sorted(self.tables))

    def scaled(self, factor) -> "SecondaryPath":
        """A copy with each table multiplied by ``factor(f_hz)`` (a (F,) complex array) at its own
        frequencies h x bΩ: the controller's model of the path (known delays, a path error)."""
        return SecondaryPath.from_tables(self.channels, self.freq_hz, {
            h: t * np.asarray(factor(h * self.freq_hz))[:, None, None] for h, t in self.tables.items()})

    def __call__(self, frequency_hz: float, harmonic: int = 1) -> np.ndarray:
        """(E, R) complex Ŝ of ``harmonic`` at bΩ = ``frequency_hz``; outside the table raises ValueError."""
        table = self.tables.get(harmonic)
        if table is None:
            raise ValueError(f"harmonic {harmonic!r} is not tabulated in the secondary path (tabulated: "
                             f"{list(self.harmonics)}; control.toml fxlms.harmonics)")
        x = (frequency_hz - self._f0) / self._df
        if not 0.0 <= x <= self._last:
            raise ValueError(f"frequency {frequency_hz:.4f} Hz is outside the tabulated secondary path "
                             f"[{self.freq_hz[0]:g}, {self.freq_hz[-1]:g}] Hz (control.toml fxlms.band_hz)")
        i = min(int(x), self._last - 1)
        a = x - i
        return (1.0 - a) * table[i] + a * table[i + 1]


def primary_path(lp, channels, band_hz, points: int, harmonics, step_size: float) -> SecondaryPath:
    """P(f) of each harmonic on the bΩ table of Ŝ: D = P F (E, 6) for hub-load phasors F, with the read delay."""
    freq = np.linspace(band_hz[0], band_hz[1], points)
    tables = {int(h): channel_response(lp, channels, h * freq, lp.B_hub) for h in harmonics}
    return SecondaryPath.from_tables(channels, freq, tables).scaled(
        lambda f: np.exp(-2j * np.pi * np.asarray(f) * step_size))
