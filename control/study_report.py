"""Text tables (the seed's Tables 4-6) of a study, and its figures (control/study_figures.py) written."""
from __future__ import annotations

from pathlib import Path

ZONES = ("cockpit", "cabin", "global")
ACTUATORS = ("FR", "FL", "RR", "RL")


def _controllers(study: dict):
    return [(k, v) for k, v in study["controllers"].items() if k != "passive"]


def format_tables(study: dict) -> str:
    rms = study["controllers"]["passive"]["rms_m_s2"]
    lines = ["", "Table 4: RMS acceleration change vs passive [%] (in brackets: the optimal harmonic bound from the "
             "linearised plant under the controller's force limit and effort weight / unconstrained); worst 0.5 s "
             "window vs passive [dB]",
             "  passive RMS [m/s^2]: " + ", ".join(f"{z} {rms[z]:.4f}" for z in ZONES),
             f"  {'controller':28s}" + "".join(f"{z:>27s}" for z in ZONES) + "".join(f"{z[:6]:>8s}" for z in ZONES)]
    for k, v in _controllers(study):
        cells = "".join(f"{v['rms_change_pct'][z]:+8.1f} ({v['optimal_rms_change_pct'][z]:+6.1f} /"
                        f"{v['unconstrained_optimal_rms_change_pct'][z]:+6.1f})" for z in ZONES)
        worst = v.get("worst_window_change_db", {})
        cells += "".join(f"{worst[z]:+8.1f}" if worst.get(z) is not None else f"{'-':>8s}" for z in ZONES)
        lines.append(f"  {k + ' ' + v['label']:28s}{cells}" + ("" if v["status"] == "completed" else f"  [{v['status']}]"))
    for title, keys in (("Table 5: maximum force [N] | command power R I_max^2 [W]", ("max_force_n", "power_w")),
                        ("Table 6: voltage [V] | current [A] (peaks)", ("voltage_v", "current_a"))):
        lines += ["", title, f"  {'controller':28s}" + "".join(f"{a:>8s}" for a in ACTUATORS) + " |"
                  + "".join(f"{a:>8s}" for a in ACTUATORS)]
        for k, v in _controllers(study):
            left = "".join(f"{v[keys[0]][a]:8.2f}" for a in ACTUATORS)
            right = "".join(f"{v[keys[1]][a]:8.2f}" for a in ACTUATORS)
            lines.append(f"  {k + ' ' + v['label']:28s}{left} |{right}")
    lines += hardware_lines(study)
    lines.append(f"\nstudy wall time {study.get('wall_time_s', float('nan')):.1f} s")
    return "\n".join(lines)


def hardware_lines(study: dict) -> list[str]:
    """Amplifier saturation, stop contacts and peak travel per run (issue 8's statistics), and warnings."""
    runs = [(k, v) for k, v in study["controllers"].items() if "peak_stroke_m" in v]
    if not runs:
        return []
    lines = ["", "Hardware: saturation [% of steps] | stop contacts | peak travel from the 1 g position [mm]",
             f"  {'run':28s}" + "".join(f"{a:>7s}" for a in ACTUATORS) + " |" + "".join(f"{a:>5s}" for a in ACTUATORS)
             + " |" + "".join(f"{a:>7s}" for a in ACTUATORS)]
    for k, v in runs:
        label = k if k == "passive" else f"{k} {v.get('label', '')}"
        lines.append(f"  {label:28s}" + "".join(f"{100 * v['saturation_fraction'][a]:7.2f}" for a in ACTUATORS) + " |"
                     + "".join(f"{v['stop_hits'][a]:5d}" for a in ACTUATORS) + " |"
                     + "".join(f"{1e3 * v['peak_stroke_m'][a]:7.2f}" for a in ACTUATORS))
        lines += [f"    warning: {w}" for w in v.get("warnings", [])]
    return lines


def figure_study(scenario, control, sensor_names, bounds: dict, completed) -> dict:
    """The part of study.json the figures read (:func:`study_header`, :func:`figure_fields`) for the
    controllers ``completed`` that have a bound, before the tables exist (complete_entries keeps
    the same ones)."""
    from davi.control.config import controller_config
    from davi.control.study import figure_fields, study_header
    return {**study_header(scenario, control, sensor_names),
            "controllers": {"passive": {}, **{cid: figure_fields(controller_config(control, cid), bounds[cid])
                                              for cid in completed if cid in bounds}}}


def expected_figures(scenario, control, sensor_names, controllers) -> dict:
    """:func:`figure_study` as the study will probably end: the ``controllers`` completed, their error
    sensors those of the nominal plant (placed sensors differ: their maps are then drawn in one go)."""
    from davi.control.config import controller_config
    from davi.control.laws.common.secondary_path import expand_channels
    bounds = {}
    for cid in controllers:
        try:
            bounds[cid] = {"error_sensors": expand_channels(controller_config(control, cid).channels, sensor_names)}
        except Exception:        # noqa: BLE001 - only a guess: the bound task reports what is wrong
            pass
    return figure_study(scenario, control, sensor_names, bounds, controllers)


def completed(infos: list[dict], results: dict) -> list[str]:
    """The controllers whose run has a result among ``results``."""
    return [i["label"].removeprefix("controller_") for i in infos if i["label"] in results and i["label"] != "passive"]


def _scene(preset: str, params=None) -> Path:
    import sys
    from davi.model.params import load_scenario
    from davi.model.scene import ensure_scene
    return ensure_scene(load_scenario(preset, params), log=lambda m: print(m, file=sys.stderr, flush=True))


def prepare_figures(preset: str, params=None) -> None:
    """The figures' work that needs no result (the scene, matplotlib, the skins), done ahead."""
    from davi.control.study_figures import prepare
    prepare(_scene(preset, params))


def figures(out: Path, study: dict, preset: str, params=None, log=print, results: dict | None = None,
            maps=None, histories=None) -> list[Path]:
    """Write the study's figures; ``results``: the runs' results by label (read from ``out`` when not
    given); ``maps``: the RMS maps' :class:`~davi.control.prepared_maps.PreparedMaps` for ``study``,
    ``histories``: its :class:`~davi.control.time_histories.PreparedHistories`.

    The two are drawn at once, the shorter one (the prepared RMS maps, else the time histories) in
    a forked copy of this process (a core each); where the platform cannot fork, or the copy fails,
    one after the other."""
    from davi.control.study_figures import rms_maps
    from davi.control.time_histories import time_histories
    draw = {"maps": (lambda: maps.save(out, study, results)) if maps is not None else      # (maps knows its scene)
            (lambda: rms_maps(out, study, _scene(preset, params), results)),
            "histories": (lambda: histories.save(out, study, results)) if histories is not None else
            (lambda: time_histories(out, study, results))}
    forked = "maps" if maps is not None else "histories"
    done = in_forked_process(draw[forked])
    draw["histories" if forked == "maps" else "maps"]()
    if done is None or not done():
        draw[forked]()
    paths = [out / "rms_maps.png", out / "time_histories.png"]
    for p in paths:
        log(f"wrote {p}")
    return paths


class FigureProcess:
    """The study's figures drawn by a process forked when the study starts (where the platform can
    fork). While the command loads the plant and starts the cluster, on the core it leaves free, the
    process sets the figures up (:func:`prepare_figures`: matplotlib, the scene, the skins); given
    the expected study (:meth:`expect`) it renders the RMS maps' frame (control/prepared_maps.py)
    and reads each result as it is saved (:meth:`finished`) while the runs compute; :meth:`request`
    then has it write the figures (:func:`figures`, two at once) while the command makes the tables,
    and :meth:`result` waits for them. Forked before any Dask or Exudyn thread exists. Ctrl-C or
    SIGTERM end it (the command keeps what it computed); :meth:`close` ends it in any case."""

    def __init__(self, preset: str, params=None):
        import multiprocessing
        context = multiprocessing.get_context("fork")
        self.connection, child_end = context.Pipe()
        self.process = context.Process(target=_quiet_child, name="davi-figures", daemon=False,   # it forks too
                                       args=(lambda: _figure_child(child_end, preset, params),))
        self.process.start()
        child_end.close()
        self.pending = False

    @classmethod
    def start(cls, preset: str, params=None) -> "FigureProcess | None":
        """A started figure process, or None where the platform cannot fork."""
        import multiprocessing
        return cls(preset, params) if "fork" in multiprocessing.get_all_start_methods() else None

    def expect(self, study: dict) -> None:
        """The figures will probably be those of ``study`` (study.json's header and the controllers'
        labels and error sensors): render what of them does not depend on the results."""
        self._send(("expect", study))

    def finished(self, label: str, path: str) -> None:
        """Run ``label``'s result is saved at ``path``: read it and reduce it for the figures now."""
        self._send(("result", label, path))

    def request(self, out: Path, study: dict) -> None:
        """Start drawing ``study``'s figures (the part of study.json they read) from the result files in ``out``."""
        self.pending = self._send(("draw", str(out), study))

    def result(self) -> tuple[list[Path] | None, str]:
        """(paths written, "") or (None, why not) of the :meth:`request`; the process ends."""
        try:
            if not self.pending:
                return None, "no figures requested"
            try:
                reply = self.connection.recv()
            except (OSError, EOFError) as exc:
                return None, f"the figure process ended ({type(exc).__name__}, exit code {self.process.exitcode})"
            return (None, reply["error"]) if "error" in reply else ([Path(p) for p in reply["paths"]], "")
        finally:
            self.close()

    def _send(self, message) -> bool:
        try:
            self.connection.send(message)
            return True
        except OSError:             # the process ended: result() says so, the command draws them itself
            return False

    def close(self) -> None:
        """End the process (now, if it is still waiting or drawing)."""
        if self.process.is_alive():
            self.process.terminate()
        self.process.join()
        self.connection.close()


def _figure_child(connection, preset: str, params) -> None:
    """:class:`FigureProcess`'s work: set up, then answer its messages until "draw" or the end of the pipe."""
    from davi.control.figure_style import without_setter_docstrings
    without_setter_docstrings()
    try:
        prepare_figures(preset, params)
    except Exception:        # noqa: BLE001 - only the set-up done ahead: figures() does it again and reports
        pass
    prepared, results = {}, {}          # {"maps": PreparedMaps, "histories": PreparedHistories} of the expected study
    while True:
        try:
            message = connection.recv()
        except EOFError:
            return
        if message[0] == "result":
            try:
                from davi.model.results import SimulationResult
                results[message[1]] = SimulationResult.load(message[2])
                for figure in prepared.values():
                    figure.add(message[1], results[message[1]])
            except Exception:   # noqa: BLE001 - then the figures read it again and report
                results.pop(message[1], None)
                prepared.clear()
            continue
        if message[0] == "expect":
            prepared = _prepared_figures(message[1], preset, params)
            continue
        out, study = Path(message[1]), message[2]
        try:
            fitting = {name: figure for name, figure in prepared.items() if figure.fits(study)}
            if "histories" in prepared and "histories" not in fitting:
                prepared["histories"].close()
            paths = figures(out, study, preset, params, log=lambda m: None, results=results, **fitting)
            connection.send({"paths": [str(p) for p in paths]})
        except Exception as exc:  # noqa: BLE001 - reported by the command, which then draws them itself
            connection.send({"error": f"{type(exc).__name__}: {exc}"})
        return


def _prepared_figures(study: dict, preset: str, params) -> dict:
    """{"maps": PreparedMaps, "histories": PreparedHistories} of the expected ``study``, each left out
    when it cannot be prepared (then drawn in one go)."""
    from davi.control.prepared_maps import PreparedMaps
    from davi.control.time_histories import PreparedHistories
    prepared = {}
    for name, make in (("maps", lambda: PreparedMaps(study, _scene(preset, params))),
                       ("histories", lambda: PreparedHistories(study))):
        try:
            prepared[name] = make()
        except Exception:       # noqa: BLE001 - only work done ahead
            pass
    return prepared


def in_forked_process(work):
    """Start ``work()`` in a forked child process; returns a function that waits for it and says
    whether it succeeded (None where the platform has no fork)."""
    import multiprocessing
    if "fork" not in multiprocessing.get_all_start_methods():
        return None
    child = multiprocessing.get_context("fork").Process(target=_quiet_child, args=(work,), name="davi-figure",
                                                        daemon=True)
    child.start()

    def wait() -> bool:
        child.join()
        return child.exitcode == 0
    return wait


def _quiet_child(work) -> None:
    """``work()`` in a forked child: Ctrl-C or SIGTERM end it at once (the command's handlers, which
    save what was computed, are the parent's)."""
    import signal
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_DFL)
    work()
