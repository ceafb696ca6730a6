"""Block stepping of the linear engine (model/engine_block.py, control/laws/estimator/block.py) against the
same runs taken one step at a time: the closed forms against their recursions, whole runs (the
hub-load estimator between its updates, the off stretch before a switch-on), the amplifier's
limits (the block falls back to single steps) and a run that diverges inside a block."""
import dataclasses

import numpy as np
import pytest

from davi.model.step_logic import ControllerBase
from davi.control.config import load_control
from davi.control.runs import make_controller
from davi.model.actuator import CurrentAmplifier
from davi.model.engine_block import BlockSignals
from davi.model.engine_linear import LinearEngine
from davi.model.simulate import simulate
from davi.model.step_logic import SimulationError, StepLogic
from short_runs import short

KEYS = ("sensor_acc", "actuator_force", "voltage", "current", "error_signals", "strut_force")


def test_block_signals_are_the_recursion():
    """z_k+1 = ez z_k + g1 f_k+1 + g0 f_k and x_k+1 = phi x_k + gr1 f_k+1 + gr0 f_k, read as
    y = Re(yz z) + yu f + yr x: P steps at once give the same channels and end state."""
    rng = np.random.default_rng(1)
    m, R, r2, E = 7, 3, 4, 5
    ez = 0.97 * np.exp(1j * rng.uniform(0, np.pi, m)) * rng.uniform(0.5, 1.0, m)
    g1, g0, yz = (rng.normal(size=s) + 1j * rng.normal(size=s) for s in ((m, R), (m, R), (E, m)))
    yu, yr = rng.normal(size=(E, R)), rng.normal(size=(E, r2))
    phi = 0.9 * np.linalg.qr(rng.normal(size=(r2, r2)))[0]
    gr1, gr0 = rng.normal(size=(r2, R)), rng.normal(size=(r2, R))
    blocks = BlockSignals(ez, yz, yu, g1, g0, 16, (phi, gr1, gr0, yr))
    z0, x0, f0 = rng.normal(size=m) + 1j * rng.normal(size=m), rng.normal(size=r2), rng.normal(size=R)
    for P in (1, 2, 9, 16):
        F = rng.normal(size=(P, R))
        z, x, f, ys = z0, x0, f0, [(yz @ z0).real + yu @ f0 + yr @ x0]
        for f_next in F:
            z, x = ez * z + g1 @ f_next + g0 @ f, phi @ x + gr1 @ f_next + gr0 @ f
            f = f_next
            ys.append((yz @ z).real + yu @ f + yr @ x)
        S, z_end, x_end = blocks.signals(z0, x0, f0, F)
        np.testing.assert_allclose(S, ys, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(z_end, z, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(x_end, x, rtol=1e-12, atol=1e-12)


def test_amplifier_block_is_its_steps(coarse_scenario):
    """unlimited + commit = step after step while no limit acts; a limit in the block: None, state kept."""
    p, h = coarse_scenario.actuator, coarse_scenario.solver.step_size
    rng = np.random.default_rng(2)
    commands, velocity = 30.0 * rng.normal(size=(12, 4)), 0.01 * rng.normal(size=(12, 4))
    one, block = CurrentAmplifier(p, h), CurrentAmplifier(p, h)
    one.step(commands[0], velocity[0])
    block.step(commands[0], velocity[0])
    forces, voltages = [], []
    for c, v in zip(commands[1:], velocity[1:]):
        forces.append(one.step(c, v))
        voltages.append(one.voltage)
    currents = block.unlimited(commands[1:])
    np.testing.assert_allclose(p.force_constant * currents, forces, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(block.commit(currents, velocity[1:]), voltages, rtol=1e-12, atol=1e-9)
    assert block.steps == one.steps and np.allclose(block.current, one.current, rtol=1e-12)
    low = CurrentAmplifier(dataclasses.replace(p, supply_voltage_v=1e-3, amplifier_limits=True), h)
    before = low.current.copy()
    assert low.commit(low.unlimited(commands), velocity) is None
    assert low.steps == 0 and np.array_equal(low.current, before)


def _both(plant, make, engine: LinearEngine, **kw):
    """The run with and without blocks: (single-step result or error, block result or error, the steps
    of each block taken: one by one, or in a controller's compiled stretch of several)."""
    out, taken = [], []
    original, stretch = StepLogic.take_block, StepLogic.stretch

    def counted(self, *args):
        n = original(self, *args)
        taken.append(n)
        return n

    def counted_stretch(self, *args):
        done = stretch(self, *args)
        if done is not None:
            taken.append(done.steps)
        return done

    for blocks in (False, True):
        engine.block_steps = blocks
        StepLogic.take_block, StepLogic.stretch = counted, counted_stretch
        try:
            out.append(simulate(plant, make(), label="block", engine="linear", linear_model=engine, **kw))
        except SimulationError as exc:
            out.append(exc)
        finally:
            StepLogic.take_block, StepLogic.stretch = original, stretch
    return out[0], out[1], taken


def _assert_same(a, b, rtol=1e-9):
    for key in KEYS:
        x, y = getattr(a, key), getattr(b, key)
        assert x.shape == y.shape, key
        np.testing.assert_allclose(y, x, rtol=rtol, atol=rtol * max(np.abs(x).max(), 1e-300), err_msg=key)


@pytest.mark.parametrize("controller, algorithm, switch_on, changes", [
    ("3", "estimator", 0.0, {}),
    ("1", "estimator", 0.5, {"harmonics": (1, 2), "computation_delay_samples": 2}),
    ("1", "fxlms", 1.0, {})])
def test_runs_in_blocks_equal_single_steps(coarse_plant, coarse_linear, controller, algorithm, switch_on, changes):
    """The estimator between its updates (most steps in blocks; also with two harmonics and a
    computation delay, switched on later) and an FXLMS off before its switch-on (the first second in
    blocks): the same run to round-off, the controller's history included."""
    plant, sc = short(coarse_plant)
    base = load_control()
    control = dataclasses.replace(base, algorithm=algorithm, fxlms=dataclasses.replace(base.fxlms, **changes))
    engine = LinearEngine.for_plant(plant, coarse_linear)
    single, block, taken = _both(plant, lambda: make_controller(coarse_linear, sc, control, controller,
                                                                switch_on=switch_on), engine)
    _assert_same(single, block)
    np.testing.assert_allclose(block.controller_state, single.controller_state, rtol=1e-9,
                               atol=1e-9 * np.abs(single.controller_state).max())
    steps = len(single.time) - 1
    share = sum(taken) / steps
    assert share > (0.8 if algorithm == "estimator" else 0.35), share


def test_a_slower_controller_steps_one_by_one(coarse_plant, coarse_linear):
    """Two integration steps per controller sample: no blocks once on (its hold), the same run."""
    plant, sc = short(coarse_plant, 1.0)
    base = load_control()
    control = dataclasses.replace(base, fxlms=dataclasses.replace(base.fxlms, sample_rate_hz=500.0))
    engine = LinearEngine.for_plant(plant, coarse_linear)
    single, block, taken = _both(plant, lambda: make_controller(coarse_linear, sc, control, "3"), engine)
    _assert_same(single, block)
    assert sum(taken) < 0.2 * (len(single.time) - 1)


def test_amplifier_limits_fall_back_to_single_steps(coarse_plant, coarse_linear):
    """A 3 V supply: the blocks where the voltage would pass it are stepped one by one, the same run."""
    plant, sc = short(coarse_plant, supply_voltage_v=3.0, amplifier_limits=True)
    engine = LinearEngine.for_plant(plant, coarse_linear)
    single, block, taken = _both(plant, lambda: make_controller(coarse_linear, sc, load_control(), "3"), engine)
    _assert_same(single, block)
    assert -1 in taken and max(block.meta["saturation_fraction"].values()) > 0.01
    assert block.meta["saturation_fraction"] == pytest.approx(single.meta["saturation_fraction"])


class _Runaway(ControllerBase):
    """Commands 1 GN from the start, in blocks or not: the plant's signals leave their bounds."""

    def __init__(self, channels):
        self.channels = list(channels)

    def update(self, t, phase, frequency_hz, signals):
        return np.full(4, 1e9)

    def plannable(self):
        return True

    def commands_ahead(self, t, phase, frequency_hz):
        return np.full((len(t), 4), 1e9)

    def read_ahead(self, signals):
        pass


def test_a_run_that_diverges_in_a_block_stops_where_single_steps_stop(coarse_plant, coarse_linear):
    plant, sc = short(coarse_plant, 0.5, amplifier_limits=False)
    engine = LinearEngine.for_plant(plant, coarse_linear)
    channels = make_controller(coarse_linear, sc, load_control(), "3").channels
    single, block, taken = _both(plant, lambda: _Runaway(channels), engine)
    assert isinstance(single, SimulationError) and isinstance(block, SimulationError)
    assert str(block) == str(single) and "out of bounds" in str(single)
    assert block.t_reached == single.t_reached < 0.5
    _assert_same(single.partial, block.partial)
