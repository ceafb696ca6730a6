"""A plant's scenario cut to a short run, for the tests that compare two ways of taking the same run."""
import dataclasses


def short(plant, duration=2.5, **actuator):
    """(plant, scenario) of ``plant`` with a ``duration`` [s] load case, no progress, and the actuator's
    parameters changed by ``actuator``."""
    s = plant.scenario
    sc = dataclasses.replace(s, rotor_load=dataclasses.replace(s.rotor_load, duration=duration),
                             solver=dataclasses.replace(s.solver, progress=False),
                             actuator=dataclasses.replace(s.actuator, **actuator))
    return dataclasses.replace(plant, scenario=sc), sc
