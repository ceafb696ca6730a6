"""``davi-simulate placement``: choose E error accelerometers, then run them in the loop.

Candidates: the named fuselage points (``--candidates named``) or every node of the fuselage's
outer surface (``mesh``), along z (``--axes z``, default) or x, y and z. The figure of a set is
the global RMS change of the optimal harmonic bound of bΩ with the force limit over the load
case (control/placement_search.py); the seed's sets 1-4 get the same figure. The chosen set is
saved as ``[controllers.placed_E]`` in ``OUT/control.toml`` (a copy of the control file used plus
that table, mesh sensors as ``[controllers.placed_E.sensors]`` coordinates), then passive and it
run on the linear engine as a study in ``OUT/loop``; ``davi-simulate study --engine linear
--control OUT/control.toml --controllers 1,3,placed_E`` runs it again next to the seed's.
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from davi.model.params_base import ParameterError

TIME_SAMPLES = 101      # instants of the load case where the bound is taken (uniform in time)
SEED_SETS = ("1", "2", "3", "4")


def load_samples(scenario, stop_at=None, samples: int = TIME_SAMPLES):
    """(distinct bΩ [Hz] at ``samples`` instants of the load case, how many instants share each, the hub
    load phasor of bΩ (6,))."""
    from davi.model.loads import RotorLoad
    rotor = RotorLoad(scenario.rotor_load)
    t = np.linspace(0.0, float(stop_at or scenario.rotor_load.duration), samples)
    f, counts = np.unique(np.round([rotor.frequency_hz(x) for x in t], 9), return_counts=True)
    return f, counts.astype(float), rotor.harmonic_phasor(1)


def responses(lp, freq_hz, hub_phasor, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(d (T, k), g (T, k, 4)) acceleration response of ``rows`` (k, n) to the hub load and the actuators."""
    from davi.model.linear import frequency_response
    q = frequency_response(lp, freq_hz, np.column_stack([lp.B_hub @ hub_phasor, lp.B_act]))   # (T, n, 5)
    a = -((2 * np.pi * freq_hz) ** 2)[:, None, None] * np.einsum("kn,tnj->tkj", rows, q)
    return a[:, :, 0], a[:, :, 1:]


def candidates(plant, lp, kind: str, axes: str) -> tuple[list[dict], np.ndarray]:
    """(descriptions, rows (C, n)) of the candidate channels: named points or surface nodes, per axis."""
    from davi.control.placement_sensors import acceleration_rows, surface_nodes
    ax = [("xyz".index(a), a) for a in ("z" if axes == "z" else "xyz")]
    if kind == "named":
        names = list(lp.sensor_names)
        desc = [{"name": n, "channel": f"{n}:{a}"} for n in names for _, a in ax]
        rows = np.array([lp.C_acc[3 * names.index(n) + k] for n in names for k, _ in ax])
        return desc, rows
    red = plant.reduced
    nodes = surface_nodes(red)
    all_rows = acceleration_rows(plant, nodes).reshape(len(nodes), 3, -1)
    desc = [{"node": int(nd), "coordinates": red.node_positions[nd].tolist(), "axis": a}
            for nd in nodes for _, a in ax]
    rows = np.concatenate([all_rows[:, k] for k, _ in ax]) if len(ax) == 1 else all_rows.reshape(-1, lp.n)
    return desc, rows


def build_problem(lp, freq_hz, hub_phasor, rows: np.ndarray, force_limit, weights=None):
    from davi.control.placement_search import PlacementProblem
    d_c, g_c = responses(lp, freq_hz, hub_phasor, rows)
    d_g, g_g = responses(lp, freq_hz, hub_phasor, lp.C_acc)
    gh = np.conj(np.swapaxes(g_g, 1, 2))
    return PlacementProblem(d_c, g_c, gh @ g_g, np.einsum("trk,tk->tr", gh, d_g), np.sum(np.abs(d_g) ** 2, axis=1),
                            force_limit, weights)


def seed_set_changes(lp, control, freq_hz, hub_phasor, weights=None) -> dict:
    """The seed's sets 1-4 on the placement's figure."""
    from davi.control.config import controller_config
    from davi.control.laws.common.secondary_path import expand_channels
    from davi.model.channels import parse_channel
    out = {}
    for cid in SEED_SETS:
        chans = expand_channels(controller_config(control, cid).channels, lp.sensor_names)
        rows = []
        for ch in chans:
            _, name, axis = parse_channel(ch, lp.sensor_names)
            rows.append(lp.C_acc[3 * lp.sensor_names.index(name) + axis])
        prob = build_problem(lp, freq_hz, hub_phasor, np.array(rows), control.fxlms.force_limit, weights)
        out[cid] = float(prob.change_pct([list(range(len(rows)))])[0])
    return out


def controller_table(name: str, chosen: list[dict], count: int) -> tuple[str, list[str], dict]:
    """(TOML text of [controllers.NAME], its channels, its placed sensors)."""
    channels, sensors = [], {}
    for i, c in enumerate(chosen):
        if "channel" in c:
            channels.append(c["channel"])
        else:
            s = f"{name}_s{i + 1}"
            sensors[s] = c["coordinates"]
            channels.append(f"{s}:{c['axis']}")
    lines = [f"\n[controllers.{name}]", f'label = "placed, {count} sensors"',
             "channels = [" + ", ".join(f'"{c}"' for c in channels) + "]", "mu_scale = 1.0"]
    if sensors:
        lines.append(f"\n[controllers.{name}.sensors]   # x, y, z [m]: snapped to the nearest fuselage surface node")
        lines += [f"{s} = [{', '.join(f'{v:.6g}' for v in xyz)}]" for s, xyz in sensors.items()]
    return "\n".join(lines) + "\n", channels, sensors


def named_start(plant, lp, mesh_desc: list[dict], freq_hz, hub_phasor, force_limit, weights, count: int, axes: str):
    """The best set over the named points, as mesh candidate indices (a start of the mesh search's
    exchange, so the mesh result is never worse than the named one)."""
    from davi.control.placement_search import greedy_exchange
    desc, rows = candidates(plant, lp, "named", axes)
    if count > len(desc):
        return ()
    chosen, _, _ = greedy_exchange(build_problem(lp, freq_hz, hub_phasor, rows, force_limit, weights), count)
    index = {(c["node"], c["axis"]): i for i, c in enumerate(mesh_desc)}
    start = []
    for i in chosen:
        name, axis = desc[i]["channel"].split(":")
        key = (plant.reduced.points[name], axis)
        if key not in index:
            return ()
        start.append(index[key])
    return (start,)


def check_count(count: int, n_candidates: int, kind: str) -> None:
    if not 1 <= count <= n_candidates:
        raise ParameterError(f"--count {count}: must be in [1, {n_candidates}], the number of {kind} candidates")


def run_placement(out: Path, preset="default", params=None, control_file=None, count=4, kind="named", axes="z",
                  scheduler=None, jobs=None, run_options=None, log=print, figures=True) -> dict:
    """Search, save the controller, run it in the loop; writes placement.json/png (and the loop study's
    figures unless ``figures`` is False); returns the JSON dict."""
    from davi.control.config import load_control
    from davi.control.placement_search import greedy_exchange
    from davi.control.runs import linear_plant_of
    from davi.control.study import run_study, study_scenario
    from davi.model.paths import data_dir
    t0 = time.perf_counter()
    run_options = dict(run_options or {})
    duration = run_options.pop("duration", None)
    control = load_control(control_file, params)
    scenario = study_scenario(preset, params, control_file, duration, run_options)
    name = f"placed_{count}"
    src = Path(control_file) if control_file else data_dir() / "control.toml"
    text = src.read_text()
    if name in control.controllers:            # before the search: nothing computed is lost
        raise ParameterError(f"{src}: already has [controllers.{name}]; pass a control file without it")
    plant, lp = linear_plant_of(preset, params, scenario.key())
    f, weights, hub = load_samples(scenario, run_options.get("stop_at"))
    desc, rows = candidates(plant, lp, kind, axes)
    check_count(count, len(desc), kind)
    log(f"placement: {len(desc)} {kind} candidates ({axes}), {count} sensors, {TIME_SAMPLES} instants of the load "
        f"case ({len(f)} distinct bΩ)")
    t_search = time.perf_counter()
    starts = named_start(plant, lp, desc, f, hub, control.fxlms.force_limit, weights, count, axes) if kind == "mesh" else ()
    problem = build_problem(lp, f, hub, rows, control.fxlms.force_limit, weights)
    chosen_idx, bound, search = greedy_exchange(problem, count, starts=starts)
    search_s = time.perf_counter() - t_search
    chosen = [desc[i] for i in chosen_idx]
    seeds = seed_set_changes(lp, control, f, hub, weights)
    table, channels, sensors = controller_table(name, chosen, count)
    out.mkdir(parents=True, exist_ok=True)
    control_out = out / "control.toml"
    control_out.write_text(text.rstrip("\n") + "\n\n# written by davi-simulate placement\n" + table)
    log(f"placement: bound {bound:+.1f} % global with {channels} ({search['evaluations']} evaluations, "
        f"{search_s:.1f} s); seed sets {seeds}; saved [controllers.{name}] in {control_out}")
    snapped = _snapped(plant, lp, sensors)
    result = {"preset": preset, "candidates": kind, "axes": axes, "count": count, "candidate_count": len(desc),
              "sensors": [_sensor_entry(c, ch, snapped) for c, ch in zip(chosen, channels)],
              "bound_global_change_pct": bound, "seed_sets_bound_global_change_pct": seeds,
              "loop_global_change_pct": None, "loop_status": "not run", "controller": name,
              "control_file": str(control_out),
              "evaluations": search["evaluations"], "exact_evaluations": search["exact_evaluations"],
              "exchanges": search["exchanges"], "exchange_from": search["exchange_from"],
              "greedy_change_pct": search["greedy_change_pct"], "search_wall_time_s": search_s,
              "wall_time_s": time.perf_counter() - t0}
    (out / "placement.json").write_text(json.dumps(result, indent=1))       # the search is kept if the loop fails
    study = run_study(out / "loop", preset, params, str(control_out), jobs, controllers=(name,), duration=duration,
                      log=log, engine="linear", scheduler=scheduler, run_options=run_options, figures=figures)
    entry = study["controllers"].get(name, {})
    result.update(loop_global_change_pct=entry.get("rms_change_pct", {}).get("global"), loop_status=entry.get("status"),
                  load_case=study.get("load_case"), wall_time_s=time.perf_counter() - t0)
    (out / "placement.json").write_text(json.dumps(result, indent=1))
    from davi.control.placement_figure import placement_figure
    log(f"wrote {out / 'placement.json'}, {placement_figure(out / 'placement.png', plant.reduced, result)}")
    return result


def _snapped(plant, lp, sensors: dict) -> dict:
    from davi.control.placement_sensors import with_sensors
    return with_sensors(plant, lp, sensors)[2] if sensors else {}


def _sensor_entry(c: dict, channel: str, snapped: dict) -> dict:
    name = channel.split(":")[0]
    if "channel" in c:
        return {"name": c["name"], "channel": channel}
    s = snapped[name]
    return {"name": name, "channel": channel, "coordinates": c["coordinates"], "node": s["node"],
            "snapped_position": s["position"], "snap_distance_m": s["distance_m"]}
