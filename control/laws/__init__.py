"""The control laws, one sub-package each, and their registry: a new law is one sub-package that
declares its :class:`~davi.control.laws.law.Law` (name, parameter dataclass, TOML table, build) and
one entry of ``LAWS`` below. Light: the parameter dataclasses only; a law's controller is imported
by its build."""
from __future__ import annotations

from davi.control.laws import estimator, fxlms, observer, selftuning
from davi.control.laws.law import Law, LawInputs

LAWS: dict[str, Law] = {law.name: law for law in (estimator.LAW, observer.LAW, fxlms.LAW, selftuning.LAW)}
ALGORITHMS = tuple(LAWS)

__all__ = ["ALGORITHMS", "LAWS", "Law", "LawInputs"]
