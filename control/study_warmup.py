"""What a study does before its tasks start: the plant built or loaded once (:func:`fill_cache`), and
for the linear engine on a local cluster what every task does first, done in the command's process
before it forks the workers (:func:`warm_tasks`, control/cluster.py)."""
from __future__ import annotations

import sys


def warm_tasks(scenario, engine: str, control, controllers) -> list[str] | None:
    """:func:`fill_cache`, and for the linear engine what every task does first, done once in this
    process before the local cluster forks its workers (control/cluster.py): the linear model, the
    imports, its engine, the engine's response to the hub load (:func:`hub_response_ahead`), a
    controller's secondary path (the plant's frequency response over the band, shared by every
    controller), the code's version. Nothing here changes a result. Returns the linear model's
    sensor names (None for the Exudyn engine)."""
    from davi.model.engines import engine_info
    if engine_info(engine).plant_kind != "linear":
        fill_cache(scenario, engine)
        return None
    from davi.control.runs import linear_model_of
    _, lp = linear_model_of(scenario, log=_stderr)
    from davi.control.runs import linear_engine_of, make_controller
    from davi.control.laws.common.secondary_path import persist_responses
    from davi.model.provenance import code_version
    import davi.model.simulate  # noqa: F401 - the run's imports (the compiled kernels among them)
    code_version()               # every result's (two git calls, remembered): asked once, not in each worker
    persist_responses()          # the nominal plant's responses from the cache, here and in the forked workers
    hub_response_ahead(linear_engine_of(scenario), scenario)
    from davi.control.config import controller_sensors
    nominal = [c for c in controllers if not controller_sensors(control, c)]
    if nominal:
        try:
            make_controller(lp, scenario, control, nominal[0])
        except Exception:         # noqa: BLE001 - only a warm-up: the run itself reports what is wrong
            pass
    return list(lp.sensor_names)


def hub_response_ahead(engine, scenario) -> None:
    """The linear ``engine``'s modal response to the hub load of ``scenario`` over its whole run (the
    same in every run of a study, and what each worker's first run otherwise computes: 0.14 s on the
    default preset), read from the cache (``hub-response``, 27 MB on the default preset, keyed by the
    plant's matrices, the step, the load history and the engine's code) or computed once and kept
    there, and handed to the engine as its own memo of it (``LinearEngine.hub_memo``), which
    checks that a run's load is that one. A memo the engine does not take as given is put back as
    it was: then each run computes it, as without this."""
    import hashlib
    import numpy as np
    from importlib import metadata
    from davi.model.cache import get_or_compute, source_files
    from davi.model.loads import RotorLoad
    before = engine.hub_memo
    try:
        h, lp = engine.h, engine.lp
        t = np.arange(int(round(scenario.rotor_load.duration / h)) + 1) * h      # the run's grid (engine_linear)
        hub = RotorLoad(scenario.rotor_load).hub_load(t).reshape(-1, 6)
        key = engine.hub_key(hub)
        inputs = {"hub_load": key, "step_s": h, "numba": metadata.version("numba"),
                  "plant": hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes()
                                                   for a in (lp.M, lp.K, lp.D, lp.B_hub))).hexdigest()}

        def compute() -> dict:
            z, x_r = engine.sys.trajectory([(engine.hub, hub)])
            return {"z": z, "x_r": x_r}
        arrays = get_or_compute("hub-response", inputs, source_files("davi.model.engine_linear"), compute,
                                log=_stderr)
        engine.hub_memo = (key, arrays["z"], arrays["x_r"])
        z, x_r = engine.hub_response(hub)
        if z is not arrays["z"] or x_r is not arrays["x_r"]:
            raise LookupError("the engine keeps its hub response otherwise")
    except Exception:             # noqa: BLE001 - only a warm-up: the runs compute it themselves
        engine.hub_memo = before


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def fill_cache(scenario, engine: str) -> None:
    """Build what the tasks load, once, before they start (a hit costs little): the plant (Exudyn
    engine) or its linear model (linear engine: the tasks then need no Exudyn model)."""
    from davi.model.engines import engine_info
    if engine_info(engine).plant_kind == "linear":
        from davi.model.linear_model import cached_linear_model
        cached_linear_model(scenario, log=_stderr)
    else:
        from davi.model.build import build
        build(scenario, log=_stderr)
