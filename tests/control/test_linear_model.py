"""The linear engine without Exudyn: the cached linear model gives the runs of the built plant.

A study's tasks on the linear engine load the plant's linearisation from the cache
(model/linear_model.py) instead of building the multibody model; the results must be those of
the built plant, bit for bit, and the step logic's tabulated phase and bΩ (the linear engine's
fast path) must be the numbers the load gives step by step.
"""
import dataclasses

import numpy as np
import pytest

from davi.control.config import load_control
from davi.control.runs import RunSpec, linear_model_of, make_controller, plant_for, scenario_for
from davi.model.linear_model import LinearModel, cached_linear_model
from davi.model.loads import RotorLoad
from davi.model.simulate import simulate
from davi.model.step_logic import Progress, StepLogic

DURATION = 0.6


def test_linear_model_round_trips_through_the_cache(coarse_plant, coarse_linear, session_cache):
    model = LinearModel.of_plant(coarse_plant, coarse_linear)
    back = LinearModel.from_arrays(coarse_plant.scenario, model.arrays())
    for f in dataclasses.fields(coarse_linear):
        a, b = getattr(coarse_linear, f.name), getattr(back.lp, f.name)
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, f.name
    assert np.array_equal(back.rotation_index, model.rotation_index) and back.unit_names == model.unit_names
    assert np.array_equal(back.q0, coarse_plant.equilibrium.q0) and back.facts == model.facts
    cached = cached_linear_model(coarse_plant.scenario)         # stored by the first call, loaded after
    again = cached_linear_model(coarse_plant.scenario)
    assert np.array_equal(cached.lp.K, coarse_linear.K) and np.array_equal(again.lp.M, coarse_linear.M)
    other = dataclasses.replace(coarse_plant.scenario,
                                sarib=dataclasses.replace(coarse_plant.scenario.sarib, bob_mass=27.0))
    with pytest.raises(ValueError, match="another plant"):
        cached.with_scenario(other)


def test_a_run_on_the_cached_model_equals_the_run_on_the_built_plant(coarse_plant, coarse_linear, session_cache):
    load = dataclasses.replace(coarse_plant.scenario.rotor_load, duration=DURATION)
    scenario = dataclasses.replace(coarse_plant.scenario, rotor_load=load)
    spec = RunSpec("controller_3", "3", "", "coarse", engine="linear", duration=DURATION, progress=False)
    model, lp, engine = plant_for(spec, scenario_for(spec))
    assert isinstance(model, LinearModel) and model is not coarse_plant
    control = load_control()
    plant = dataclasses.replace(coarse_plant, scenario=scenario)
    built = simulate(plant, make_controller(coarse_linear, scenario, control, "3"), engine="linear", progress=False)
    cached = simulate(model, make_controller(lp, model.scenario, control, "3"), engine="linear", progress=False,
                      linear_model=engine)
    for name in ("sensor_acc", "strut_force", "actuator_force", "error_signals", "q", "qdd_second_moment",
                 "voltage"):
        assert np.array_equal(getattr(built, name), getattr(cached, name)), name
    keys = ("mesh_hash", "n_coordinates", "n_fuselage_vertices", "static_strut_force_n", "engine", "plant_hash")
    assert {k: built.meta[k] for k in keys} == {k: cached.meta[k] for k in keys}
    assert linear_model_of(model.scenario)[1] is lp              # loaded once per process
    with pytest.raises(TypeError, match="Exudyn engine needs the Plant"):
        simulate(model, None, engine="exudyn", progress=False)


def test_tabulated_phase_and_frequency_are_the_step_by_step_ones(coarse_scenario):
    for case in ("sweep", "tone"):
        load = RotorLoad(dataclasses.replace(coarse_scenario.rotor_load, case=case))
        logic = StepLogic(load, None, 4, 5e-4, Progress("x", 1.0, False))
        t = np.arange(20001) * 5e-4
        logic.schedule(t)
        times, phases, freqs = logic._grid
        for k in (0, 1, 777, 10000, 20000):
            assert times[k] == t[k] and phases[k] == load.phase_rad(t[k]) and freqs[k] == load.frequency_hz(t[k])


def test_a_linear_task_needs_no_exudyn_model(coarse_plant, session_cache, tmp_path):
    """With the linear model cached, a linear run (a study's task) imports neither Exudyn nor NGsolve."""
    import json
    import subprocess
    import sys
    cached_linear_model(coarse_plant.scenario)
    code = ("import json, sys\n"
            "from davi.control.runs import RunSpec, run_one\n"
            f"info = run_one(RunSpec('controller_3', '3', {str(tmp_path / 'c3.npz')!r}, 'coarse', engine='linear', "
            "duration=0.5, progress=False))\n"
            "print(json.dumps([info['status'], 'exudyn' in sys.modules, 'ngsolve' in sys.modules]))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == ["completed", False, False]
