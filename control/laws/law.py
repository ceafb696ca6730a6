"""What a control law declares to the registry (control/laws/__init__.py), and what its build gets."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable


@dataclass(frozen=True)
class LawInputs:
    """What every law's controller is built from (control/runs.py makes it).

    ``path``: the secondary-path table Ŝ of the controller's channels (from ``model_lp``);
    ``model_lp``: the linearised plant the controller's model comes from (its own or another
    aircraft's); ``channels``: the expanded error channels; ``scenario``: the run's plant scenario
    (step size, actuator); ``sampling``: the ``[fxlms]`` table (the sampling keys every law shares);
    ``sampling_args``: the shared keyword arguments of
    :class:`~davi.control.laws.common.sampled.SampledController` (rate, delay, reference, harmonics,
    path error); ``switch_on``: the switch-on time [s]; ``mu_scale``: the controller table's step
    scale (FXLMS); ``build_law``: name -> the controller of that law on the same inputs (a law that runs
    another inside it)."""
    path: Any
    model_lp: Any
    channels: list
    scenario: Any
    sampling: Any
    sampling_args: dict
    switch_on: float
    mu_scale: float
    build_law: Any = None


@dataclass(frozen=True)
class Law:
    """A control law: its ``name`` (``--algorithm``, the ``algorithm`` keys), its parameter dataclass
    ``params`` read from the TOML table ``table``, ``legacy_prefix``: the prefix its keys had in
    ``[fxlms]`` (still read there; None: none), and ``build(inputs: LawInputs, params) -> controller``
    (a :class:`~davi.model.step_logic.Controller`). ``summary``: one line for the help."""
    name: str
    params: type
    table: str
    build: Callable
    summary: str
    legacy_prefix: str | None = None
