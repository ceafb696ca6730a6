"""What a study does before its tasks start: the plant built or loaded once (:func:`fill_cache`), and
for the linear engine on a local cluster what every task does first, done in the command's process
before it forks the workers (:func:`warm_tasks`, control/cluster.py)."""
from __future__ import annotations

import sys


def warm_tasks(scenario, engine: str, control, controllers) -> list[str] | None:
    """:func:`fill_cache`, and for the linear engine what every task does first, done once in this
    process before the local cluster forks its workers (control/cluster.py): the imports, the linear
    model and its engine, a controller's secondary path (the plant's frequency response over the
    band, shared by every controller), the code's version. Nothing here changes a result. Returns
    the linear model's sensor names (None for the Exudyn engine)."""
    if engine != "linear":
        fill_cache(scenario, engine)
        return None
    from davi.control.runs import _linear_engine, linear_model_of, make_controller
    from davi.control.secondary_path import persist_responses
    from davi.model.provenance import code_version
    import davi.model.simulate  # noqa: F401 - the run's imports (scipy.linalg among them)
    code_version()               # every result's (two git calls, remembered): asked once, not in each worker
    persist_responses()          # the nominal plant's responses from the cache, here and in the forked workers
    _, lp = linear_model_of(scenario, log=_stderr)
    _linear_engine(scenario)
    from davi.control.config import controller_sensors
    nominal = [c for c in controllers if not controller_sensors(control, c)]
    if nominal:
        try:
            make_controller(lp, scenario, control, nominal[0])
        except Exception:         # noqa: BLE001 - only a warm-up: the run itself reports what is wrong
            pass
    return list(lp.sensor_names)


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def fill_cache(scenario, engine: str) -> None:
    """Build what the tasks load, once, before they start (a hit costs little): the plant (Exudyn
    engine) or its linear model (linear engine: the tasks then need no Exudyn model)."""
    if engine == "linear":
        from davi.model.linear_model import cached_linear_model
        cached_linear_model(scenario, log=_stderr)
    else:
        from davi.model.build import build
        build(scenario, log=_stderr)
