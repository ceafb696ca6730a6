"""davi-model entry point on the coarse preset, and the scene/result files read by the viewer's reader."""
import json

import numpy as np

from davi.model.cli import main


def test_modes_json_and_export(tmp_path, capsys):
    out_json, out_npz = tmp_path / "modes.json", tmp_path / "lin.npz"
    plot = tmp_path / "tr.png"
    assert main(["modes", "--preset", "coarse", "--json", str(out_json), "--export", str(out_npz),
                 "--plot", str(plot)]) == 0
    assert plot.stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "Isolated SARIB unit anti-resonance" in text and "Craig-Bampton vs full FE" in text
    r = json.loads(out_json.read_text())
    assert r["load_factor"] == 1.0                       # the default flight condition: 1 g
    f = np.array(r["frequencies_hz"])
    assert np.all(np.diff(f) >= 0) and np.sum(np.abs(f) < 0.5) == 6
    assert abs(r["antiresonance_hz"]["model"] - 17.0) < 0.1
    assert r["cb_max_rel_error"] < 0.01
    assert r["linear_vs_nonlinear"]["max_amplitude_rel_error"] < 0.02
    assert r["linear_vs_nonlinear"]["max_phase_error_deg"] < 2.0
    z = np.load(out_npz)
    assert float(z["load_factor"]) == 1.0
    n = len(f)
    assert z["M"].shape == z["K"].shape == z["D"].shape == (n, n)
    assert z["B_hub"].shape == (n, 6) and z["B_act"].shape == (n, 4)
    assert z["C_acc"].shape == (3 * len(z["sensor_names"]), n)


def test_bad_parameter_file_exit_code(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[sarib]\nbob_mass = -1.0\n")
    assert main(["modes", "--preset", "coarse", "--params", str(bad)]) == 2
    assert "bad.toml: sarib.bob_mass = -1.0 is outside the allowed range (0, 200] kg" in capsys.readouterr().err


def test_scene_and_result_pass_the_viewer_reader(tmp_path, capsys, coarse_plant, coarse_tone_17):
    from davi.viewer.artifacts import load_result, load_scene
    scene_file = tmp_path / "scene.npz"
    assert main(["scene", "--preset", "coarse", "--out", str(scene_file)]) == 0
    assert capsys.readouterr().out.strip().splitlines()[-1] == str(scene_file)
    scene = load_scene(scene_file)
    res_file = coarse_tone_17.save(tmp_path / "passive.npz")
    load_result(res_file, scene)          # raises ArtifactError on any mismatch
    with np.load(scene_file) as z:
        assert z["mesh_hash"] == coarse_plant.reduced.cache_key
        assert z["fuselage_C"].shape[1] == coarse_tone_17.q.shape[1]
