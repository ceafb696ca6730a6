"""Operating conditions end to end: bad input fails before any simulation; in the loop on the coarse
plant, a path phase error, two harmonics, a speed profile with the tachometer reference.

Path phase error (benchmarks/bench_path_error.py, controller 1, 17 Hz tone, tau = 16 periods, 6 s of
control, bΩ error of the last second vs passive): -120 deg +31.4 dB, -100 +18.3, -90 +7.1, -75 -15.1,
-60 -36.7, 0 -44.2, +60 -23.3, +75 -14.7, +90 -5.8 (still falling), +100 +0.2 (growing), +120 +11.8.
So the loop diverges beyond about -85 deg and +95 deg, not at the ±90 deg of slow adaptation: the
averaged loop with the plant's dynamics (det(s I + k e^{-jφ} S(f0)ᴴ S(f0 + s/2πj)) = 0, the 16.1 and
17.6 Hz modes turning S's phase within the adaptation bandwidth, unequally above and below 17 Hz)
predicts -85.5 deg and +88.2 deg at tau = 16 (±89.4 deg at tau = 64).
"""
import dataclasses

import numpy as np
import pytest

from davi.control.cli import main
from davi.control.config import load_control
from davi.control.runs import make_controller
from davi.model.checks import fit_harmonic
from davi.model.paths import data_dir
from davi.model.simulate import simulate

CASES = data_dir() / "cases"


def edited_control(tmp_path, old, new):
    text = (data_dir() / "control.toml").read_text()
    assert old in text
    path = tmp_path / "control.toml"
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.fixture
def no_build(monkeypatch):
    """Bad input must fail before the plant is built: building raises."""
    import davi.model.build

    def trap(*a, **k):
        raise AssertionError("the plant was built")

    monkeypatch.setattr(davi.model.build, "build", trap)


def run_cli(argv, tmp_path, capsys):
    code = main([*argv, "--preset", "coarse", "--out", str(tmp_path)])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("extra, pattern", [
    (["run", "--controller", "1", "--stop-at", "12"],
     r"--stop-at 12 s must be in \(0, 10\] s, the load case's duration"),
    (["run", "--controller", "1", "--duration", "4", "--stop-at", "5"], r"--stop-at 5 s must be in \(0, 4\] s"),
    (["run", "--controller", "1", "--case", "profile", "--params", "PROFILE_OUT"],
     r"the load case spans bΩ = 17-21 Hz, outside the tabulated secondary path \[14\.0, 20\.0\] Hz "
     r"\(control\.toml fxlms\.band_hz; allowed bΩ range: that band\)"),
    (["run", "--controller", "1", "--control", "RATE"],
     r"1 / fxlms\.sample_rate_hz = 1\.33333 ms is not a whole multiple of the integration step "
     r"solver\.step_size = 1 ms"),
    (["study", "--controllers", "1", "--control", "RATE"], r"is not a whole multiple of the integration step"),
    (["run", "--controller", "1", "--params", "BAD_PROFILE"], r"speed_profile times must increase"),
    (["study", "--params", "BAD_PROFILE"], r"speed_profile times must increase"),
])
def test_bad_operating_input_fails_before_building(extra, pattern, tmp_path, capsys, no_build):
    files = {"PROFILE_OUT": '[rotor_load]\ncase = "profile"\nspeed_profile = [[0.0, 17.0], [2.0, 21.0]]\n',
             "BAD_PROFILE": '[rotor_load]\ncase = "profile"\nspeed_profile = [[0.0, 17.0], [2.0, 16.0], [1.0, 16.0]]\n'}
    argv = []
    for a in extra:
        if a in files:
            path = tmp_path / f"{a}.toml"
            path.write_text(files[a])
            a = str(path)
        elif a == "RATE":
            a = str(edited_control(tmp_path, "sample_rate_hz = 1000.0", "sample_rate_hz = 750.0"))
        argv.append(a)
    code, err = run_cli(argv, tmp_path, capsys)
    assert code == 2, err
    assert err.startswith("davi-simulate: ")
    import re
    assert re.search(pattern, err), err
    assert not list(tmp_path.glob("*.npz"))


@pytest.mark.slow
def test_harmonic_not_tabulated(coarse_linear):
    from davi.control.laws.fxlms.controller import FxlmsController
    from davi.control.laws.common.secondary_path import SecondaryPath
    path = SecondaryPath(coarse_linear, ["pilot_seat:z"], (14.0, 20.0), 25, harmonics=(1,))
    with pytest.raises(ValueError, match=r"harmonic 2 is not tabulated in the secondary path \(tabulated: \[1\]; "
                                         r"control\.toml fxlms\.harmonics\)"):
        FxlmsController(path, 5e-4, 16.0, harmonics=(1, 2))


# --- in the loop (coarse) --------------------------------------------------------------------------
TONE = 17.0
ON = 1.0


def tone_plant(plant, duration, **load):
    s = plant.scenario
    rl = dataclasses.replace(s.rotor_load, case="tone", tone_hz=TONE, duration=duration, **load)
    return dataclasses.replace(plant, scenario=dataclasses.replace(s, rotor_load=rl))


def with_fxlms(control, **changes):
    """The seed's FXLMS law (not the shipped default) with ``changes`` to the [fxlms] table."""
    return dataclasses.replace(control, algorithm="fxlms", algorithms={},
                               fxlms=dataclasses.replace(control.fxlms, **changes))


def harmonic_power(res, t0, t1, harmonic=1, freq=TONE):
    t, e = res.time, res.error_signals
    k = (t >= t0) & (t < t1)
    return sum(abs(fit_harmonic(t[k], e[k, i], harmonic * freq)) ** 2 for i in range(e.shape[1]))


def harmonic_db(res, harmonic=1, freq=TONE):
    """bΩ (or 2bΩ) error power of the last second relative to the second before switch-on [dB]."""
    end = res.time[-1] + 1e-9
    return 10 * np.log10(harmonic_power(res, end - 1.0, end, harmonic, freq) /
                         harmonic_power(res, ON - 1.0, ON, harmonic, freq))


@pytest.mark.slow
@pytest.mark.parametrize("phase, converges", [(60.0, True), (-60.0, True), (-100.0, False), (100.0, False)])
def test_path_phase_error_in_the_loop(coarse_plant, coarse_linear, phase, converges):
    """Controller 1 at 17 Hz, tau = 16 periods, with Ŝ rotated by the phase error: ±60 deg still converge,
    ±100 deg diverge. 4 s of control: converging runs are below -10 dB and still falling (measured -24.4 /
    -17.2 dB, -9.7 / -2.8 dB in the last second for -60 / +60 deg); diverging ones grow (measured
    +3.5 dB / +1.3 dB in the last second for -100 / +100 deg, +11.6 / -2.3 dB vs passive)."""
    duration = 5.0
    plant = tone_plant(coarse_plant, duration)
    ctrl = make_controller(coarse_linear, plant.scenario, with_fxlms(load_control(), path_error_phase_deg=phase),
                           "1", switch_on=ON)
    res = simulate(plant, ctrl, duration=duration, label=f"phase {phase:+g}", progress=False)
    db = harmonic_db(res)
    end = res.time[-1] + 1e-9
    growth = 10 * np.log10(harmonic_power(res, end - 1.0, end) / harmonic_power(res, end - 2.0, end - 1.0))
    print(f"path phase error {phase:+.0f} deg: bΩ error {db:+.1f} dB vs passive, {growth:+.1f} dB in the last second")
    if converges:
        assert db < -10.0 and growth < 0.0
    else:
        assert growth > 1.0


@pytest.mark.slow
def test_two_harmonics_in_the_loop(coarse_plant, coarse_linear):
    """8 kN at bΩ = 17 Hz and 2.5 kN at 2bΩ = 34 Hz (vertical), controller 1 with harmonics [1, 2] at
    h = 0.25 ms (the 2bΩ scenario's step; the controller keeps its 1 kHz: m = 4, Ŝ with the hold of 4
    steps). Both harmonics of the seat errors fall below -10 dB after 3.5 s of control, and the joint
    force limit holds."""
    duration = 4.5
    plant = tone_plant(coarse_plant, duration, amplitudes_2=(0.0, 0.0, 2500.0, 0.0, 0.0, 0.0))
    s = plant.scenario
    plant = dataclasses.replace(plant, scenario=dataclasses.replace(
        s, solver=dataclasses.replace(s.solver, step_size=2.5e-4)))
    ctrl = make_controller(coarse_linear, plant.scenario, with_fxlms(load_control(), harmonics=(1, 2)), "1",
                           switch_on=ON)
    assert ctrl.m == 4 and ctrl.harmonics == (1, 2)
    res = simulate(plant, ctrl, duration=duration, label="two harmonics", progress=False)
    db1, db2 = harmonic_db(res, 1), harmonic_db(res, 2)
    Y = ctrl.law.amplitudes
    print(f"two harmonics: bΩ {db1:+.1f} dB, 2bΩ {db2:+.1f} dB; |Y1| {np.abs(Y[0]).round(1)} N, |Y2| {np.abs(Y[1]).round(1)} N")
    assert db1 < -10.0 and db2 < -10.0
    assert np.all(np.abs(Y[1]) > 0.1)                                # the 2bΩ core really acts
    assert np.all(np.abs(Y).sum(axis=0) <= ctrl.law.force_limit)
    assert res.controller_state.shape[1] == 16                        # 2 weights x 4 actuators x 2 harmonics


@pytest.mark.slow
def test_flight_case_with_tachometer_runs_from_the_cli(tmp_path, capsys):
    """The 100 % -> 95 % NR case of the library, controller 1, stopped at 3 s (the transition ends at 4 s):
    the saved result says which reference the controller had and where the run stopped."""
    from davi.model.results import SimulationResult
    code = main(["run", "--preset", "coarse", "--controller", "1", "--params", str(CASES / "nr_transition.toml"),
                 "--stop-at", "3", "--out", str(tmp_path)])
    assert code == 0, capsys.readouterr().err
    res = SimulationResult.load(tmp_path / "controller_1.npz")
    assert res.meta["reference"] == "tachometer" and res.meta["load_case"] == "profile"
    assert res.time[-1] == pytest.approx(3.0)
    assert res.frequency_hz[-1] == pytest.approx(17.0 - 0.85 * 0.5, abs=1e-3)        # mid-ramp at 3 s
