"""davi-view on the real coarse model: the producer subprocess builds the scene, a real run is shown."""
from __future__ import annotations

import subprocess
import sys


def test_view_real_coarse_scene_and_result(tmp_path, coarse_tone_17):
    results = tmp_path / "results"
    coarse_tone_17.save(results / "passive.npz")
    proc = subprocess.run([sys.executable, "-m", "davi.viewer.cli", "--preset", "coarse", "--results", str(results),
                           "--port", "0", "--plain", "--duration", "0.5"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "1 result(s)" in proc.stdout and "serving on http://127.0.0.1:" in proc.stdout
    assert "problem" not in proc.stderr.lower(), proc.stderr


def _davi_view():
    from pathlib import Path
    return str(Path(sys.executable).with_name("davi-view"))      # the console script, as a user runs it


def test_a_davi_folder_in_the_working_directory_cannot_shadow_the_scene_producer(tmp_path, coarse_plant):
    marker = tmp_path / "planted-code-ran"
    for pkg in ("davi", "davi/model"):
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    (tmp_path / "davi/model/cli.py").write_text(f"open({str(marker)!r}, 'w').write('x')\nprint('/nonexistent/scene.npz')\n")
    proc = subprocess.run([_davi_view(), "--preset", "coarse", "--port", "0", "--plain", "--duration", "0.3"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert not marker.exists()
    assert proc.returncode == 0, proc.stderr
    assert "-I -m davi.model.cli scene" in proc.stdout and "serving on http://127.0.0.1:" in proc.stdout


def test_a_damaged_cached_scene_is_rebuilt(coarse_plant, session_cache):
    ok = subprocess.run([_davi_view(), "--preset", "coarse", "--port", "0", "--plain", "--duration", "0.2"],
                        capture_output=True, text=True, timeout=600)
    assert ok.returncode == 0, ok.stderr
    # earlier tests may have cached other scenes: damage them all, the command names the one it reads
    original = {p: p.read_bytes() for p in session_cache.glob("scene-*.npz")}
    for p, data in original.items():
        p.write_bytes(data[:100] + b"\x00" * 8 + data[108:])
    proc = subprocess.run([_davi_view(), "--preset", "coarse", "--port", "0", "--plain", "--duration", "0.2"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    named = [p for p in original if f"cache: {p}: array file damaged" in proc.stderr]
    assert len(named) == 1 and "rebuilding it" in proc.stderr, proc.stderr
    scene = named[0]
    assert scene.read_bytes() != original[scene][:100] + b"\x00" * 8 + original[scene][108:]
    for p, data in original.items():        # the others as they were
        if p != scene:
            p.write_bytes(data)
