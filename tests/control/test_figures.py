"""Every report figure renders (Agg) from a small synthetic study, is not blank and carries its titles."""
from __future__ import annotations

import io
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
import synthetic_results  # noqa: E402

from davi.control.figure_style import facing_faces  # noqa: E402
from davi.control.study_figures import rms_maps, rms_maps_figure  # noqa: E402
from davi.control.time_histories import time_histories, time_histories_figure  # noqa: E402
from davi.control.tone import tone_figure  # noqa: E402
from davi.model.report import transmissibility_figure  # noqa: E402


def texts(fig) -> str:
    """Every title, suptitle, label, legend entry and free text of a figure, joined."""
    import matplotlib.text
    return "\n".join(t.get_text() for t in fig.findobj(matplotlib.text.Text))


def assert_not_blank(fig, min_ink=0.05):
    """At least ``min_ink`` of the pixels differ from white and the image has more than a few colours."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=40)
    import matplotlib.image
    img = matplotlib.image.imread(io.BytesIO(buf.getvalue()))[..., :3]
    ink = np.mean(np.any(img < 0.95, axis=2))
    assert ink > min_ink, f"only {ink:.1%} of the figure is drawn"
    assert len(np.unique((img * 255).astype(np.uint8).reshape(-1, 3), axis=0)) > 50


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    return folder, synthetic_results.write_study(folder), synthetic_results.write_scene(folder / "scene.npz")


def test_rms_maps_show_every_run_with_sensor_sets_and_load_case(study):
    folder, data, scene = study
    fig = rms_maps_figure(folder, data, scene)
    text = texts(fig)
    assert "swept 15 -> 19 Hz in 2 s" in fig._suptitle.get_text() and "Fz 8 kN" in fig._suptitle.get_text()
    assert "controller 1 (test set: pilot_seat:z, copilot_seat:z)" in text
    assert "controller 5 (test set: strut_FR, strut_FL, strut_RR, strut_RL)" in text
    assert "passive suspension" in text and "left (port) side" in text     # the passive row is not blank
    assert "RMS change vs passive" in text and "error accelerometer" in text and "strut-force sensor" in text
    # the passive row's second panel is coloured by its RMS (not a blank change map)
    passive_change_panel = fig.axes[1]
    skin = np.asarray(passive_change_panel.artists[0].get_array())
    drawn = skin[..., 3] > 0
    assert 0.2 < drawn.mean() < 0.9                      # the skins, not the whole panel
    assert len(np.unique(skin[drawn][:, :3], axis=0)) > 2     # coloured by the RMS, not flat
    # error sensors are drawn: controller 1's row has white markers
    marks = [c for c in fig.axes[2].collections if c.get_offsets().shape[0] == 2]
    assert marks, "controller 1's two error sensors are not marked"
    assert_not_blank(fig)
    import matplotlib.pyplot as plt
    plt.close(fig)
    assert rms_maps(folder, data, scene).stat().st_size > 50_000


def test_time_histories_have_a_frequency_axis_and_distinct_lines(study):
    folder, data, _ = study
    fig = time_histories_figure(folder, data)
    text = texts(fig)
    assert "bΩ [Hz]" in text and "moving RMS over 0.25 s" in text and "swept 15 -> 19 Hz" in text
    lines = [ln for ln in fig.axes[0].get_lines()]
    styles = {(ln.get_color(), str(ln.get_linestyle())) for ln in lines}
    assert len(styles) == len(lines) == 3
    passive = next(ln for ln in lines if ln.get_label() == "passive suspension")
    assert passive.get_linewidth() > max(ln.get_linewidth() for ln in lines if ln is not passive)
    assert_not_blank(fig)
    import matplotlib.pyplot as plt
    plt.close(fig)
    assert time_histories(folder, data).stat().st_size > 30_000


def test_tone_figure_in_db_with_switch_on_and_named_weights():
    res = synthetic_results.sweep_result("controller_1", 0.5, ["pilot_seat:z", "copilot_seat:z"], duration=4.0)
    fig = tone_figure(res, switch_on=2.0)
    text = texts(fig)
    assert "dB" in text and "controller switched on, t = 2 s" in text and fig._suptitle.get_text()
    assert "FR cos component" in text and "RL sin component" in text
    assert "cos and sin components" in text
    force_lines = fig.axes[2].get_lines()[:4]
    assert len({(ln.get_color(), str(ln.get_linestyle())) for ln in force_lines}) == 4
    assert_not_blank(fig)
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_transmissibility_figure_labels_the_band_and_lines():
    f = np.linspace(14, 20, 61)
    curve = {"freq_hz": f, "transmissibility": 0.01 + (f - 17) ** 2, "cabin_accelerance": 1e-5 + (f - 17) ** 2,
             "global_accelerance": 2e-5 + (f - 17) ** 2}
    r = {"transmissibility_curve": curve, "antiresonance_hz": {"model": 17.0}, "preset": "coarse",
         "passive_notch_hz": {"transmitted_force": 17.0}, "sweep_band_hz": [15.0, 19.0]}
    fig = transmissibility_figure(r)
    text = texts(fig)
    assert "bΩ sweep band of the study, 15-19 Hz" in text and "isolated unit anti-resonance" in text
    assert "transmitted-force notch" in text and "coarse preset" in text
    assert_not_blank(fig)
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_skins_cull_the_faces_turned_away():
    import trimesh
    box = trimesh.creation.box(extents=(2, 2, 2))
    verts, faces = np.asarray(box.vertices), np.asarray(box.faces)
    top, _ = facing_faces(verts, faces, "top")
    bottom, _ = facing_faces(verts, faces, "bottom")
    centers = verts[faces].mean(axis=1)[:, 2]
    assert np.all(centers[top] > -1.0 + 1e-9) and np.any(centers[top] == 1.0)
    assert np.all(centers[bottom] < 1.0 - 1e-9) and set(top).isdisjoint(bottom)


def test_skin_face_images_show_the_skins_faces(study):
    """A panel's face image: the faces' indices where the skins are, -1 around them."""
    from davi.control.study_figures import SkinGeometry
    _, _, scene = study
    with np.load(scene) as z:
        verts, faces = z["fuselage_vertices"], z["fuselage_faces"]
    drawn = SkinGeometry(verts, faces).face_image(("top", "bottom"), 300, 140)
    assert drawn.shape == (140, 300) and drawn.min() == -1
    assert 0.2 < (drawn >= 0).mean() < 0.9 and drawn.max() < len(faces)
    assert len(np.unique(drawn)) > 20


def test_skin_panel_picture_is_drawn_pixel_for_pixel_over_its_axes():
    """A skin panel's picture, made at its axes' size in pixels, lands on that box (up to the rounding
    of its corner) with its top row on top; saved at another resolution it is scaled, not dropped."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from davi.control.study_figures import panel_picture
    fig = Figure(figsize=(4, 3), dpi=90)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.2, 0.25, 0.6, 0.5))
    ax.set_axis_off()
    w, h = round(0.6 * 4 * 90), round(0.5 * 3 * 90)
    picture = np.zeros((h, w, 4), np.uint8)
    picture[..., 3] = 255
    picture[: h // 2, :, 0] = 255                              # top half red, bottom half black
    ax.add_artist(panel_picture(picture))
    fig.canvas.draw()
    pixels = np.asarray(fig.canvas.buffer_rgba())
    red = np.all(pixels == (255, 0, 0, 255), axis=2)
    black = np.all(pixels == (0, 0, 0, 255), axis=2)
    assert red.sum() == (h // 2) * w and black.sum() == (h - h // 2) * w
    rows_red, rows_black = np.nonzero(red.any(axis=1))[0], np.nonzero(black.any(axis=1))[0]
    assert rows_red.max() < rows_black.min()                   # the top row on top
    top, left = np.nonzero(red)[0].min(), np.nonzero(red)[1].min()
    assert abs(left - 0.2 * 4 * 90) <= 1 and abs(top - (1 - 0.75) * 3 * 90) <= 1
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=45)
    import matplotlib.image
    small = matplotlib.image.imread(io.BytesIO(buf.getvalue()))
    assert np.all(small[..., :3] == (1, 0, 0), axis=2).sum() > 0.8 * (h // 4) * (w // 2)
