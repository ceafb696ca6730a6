"""davi.model: the plant (parameters, fuselage FE + Craig-Bampton, Exudyn build, loads, actuator, linearisation, time stepping)."""
