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
