"""The cache (model/cache.py): no code from its files, damaged entries rebuilt, keys on the
sources, private folder, one computation at a time."""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from davi.model import cache
from davi.model.params_base import ParameterError


class Planted:
    """Unpickling this runs code: it creates the file ``marker``."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _compute_counter(calls):
    def compute():
        calls.append(1)
        return {"x": np.arange(5.0), "names": cache.json_array({"a": 1})}
    return compute


def _entry(folder, name="t", inputs=None):
    key, _ = cache.entry_key(name, inputs or {"n": 1}, [])
    return cache.Entry(folder, name, key)


def test_second_call_loads_without_computing(tmp_path):
    calls, log = [], []
    a = cache.get_or_compute("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    b = cache.get_or_compute("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    assert len(calls) == 1 and not log
    np.testing.assert_array_equal(a["x"], b["x"])
    assert cache.from_json(b["names"]) == {"a": 1}
    cache.get_or_compute("t", {"n": 2}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    assert len(calls) == 2                       # other inputs, other entry


@pytest.mark.parametrize("damage", ["truncate", "empty", "flip8", "manifest"])
def test_damaged_entry_is_a_miss_that_says_so_and_rebuilds(tmp_path, damage):
    calls, log = [], []
    cache.get_or_compute("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    entry = _entry(tmp_path)
    data = entry.arrays.read_bytes()
    if damage == "truncate":
        entry.arrays.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        entry.arrays.write_bytes(b"")
    elif damage == "flip8":
        middle = len(data) // 2
        entry.arrays.write_bytes(data[:middle] + bytes(b ^ 0xFF for b in data[middle:middle + 8]) + data[middle + 8:])
    else:
        entry.manifest.write_text("{not json")
    again = cache.get_or_compute("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    assert len(calls) == 2
    assert len(log) == 1 and str(entry.arrays) in log[0] and "rebuilding" in log[0]
    np.testing.assert_array_equal(again["x"], np.arange(5.0))
    log.clear()
    cache.get_or_compute("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    assert len(calls) == 2 and not log           # the rebuilt entry is good again


@pytest.mark.parametrize("damage", ["flip8", "truncate", "manifest"])
def test_ensure_file_rebuilds_a_damaged_entry_before_it_hands_out_its_path(tmp_path, damage):
    """ensure_file (the path for a reader in another process: it does not read the arrays, so only the
    manifest's size and SHA-256 stand between a damaged file and that reader) rebuilds a damaged
    entry and says so: a few bytes flipped inside an array, a truncated file, a broken manifest."""
    calls, log = [], []
    path = cache.ensure_file("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    good = path.read_bytes()
    if damage == "flip8":                             # inside the array's bytes as stored, same size
        start = good.index(np.arange(5.0).tobytes()) + 8
        path.write_bytes(good[:start] + bytes(b ^ 0xFF for b in good[start:start + 8]) + good[start + 8:])
    elif damage == "truncate":
        path.write_bytes(good[: len(good) // 2])
    else:
        _entry(tmp_path).manifest.write_text("{not json")
    again = cache.ensure_file("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    assert again == path and len(calls) == 2
    assert len(log) == 1 and str(path) in log[0] and "rebuilding" in log[0]
    with np.load(again) as z:
        np.testing.assert_array_equal(z["x"], np.arange(5.0))
    log.clear()
    cache.ensure_file("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    assert len(calls) == 2 and not log


def _plant_pickle(entry, marker, forge_manifest: bool):
    payload = np.empty(1, dtype=object)
    payload[0] = Planted(str(marker))
    with open(entry.arrays, "wb") as fh:
        np.savez(fh, x=payload)
    if forge_manifest:  # an attacker who also rewrites the manifest to match the planted file
        manifest = json.loads(entry.manifest.read_text())
        manifest["size"] = entry.arrays.stat().st_size
        manifest["sha256"] = hashlib.sha256(entry.arrays.read_bytes()).hexdigest()
        entry.manifest.write_text(json.dumps(manifest))


@pytest.mark.parametrize("forge_manifest", [False, True])
def test_planted_pickle_never_runs(tmp_path, forge_manifest):
    calls, log = [], []
    cache.get_or_compute("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    entry, marker = _entry(tmp_path), tmp_path / "pwned"
    _plant_pickle(entry, marker, forge_manifest)
    with np.load(entry.arrays, allow_pickle=True) as z:   # the payload is live: unpickling runs it
        z["x"]
    assert marker.exists()
    marker.unlink()
    out = cache.get_or_compute("t", {"n": 1}, [], _compute_counter(calls), log=log.append, folder=tmp_path)
    assert not marker.exists()
    assert len(calls) == 2 and str(entry.arrays) in log[0]
    np.testing.assert_array_equal(out["x"], np.arange(5.0))


def test_object_arrays_are_refused_on_write(tmp_path):
    with pytest.raises(TypeError, match="json_array"):
        cache.get_or_compute("t", {}, [], lambda: {"x": np.array([{}], dtype=object)}, folder=tmp_path)


def test_folder_is_private_and_a_shared_one_is_refused(tmp_path, monkeypatch):
    new = tmp_path / "fresh" / "cache"
    monkeypatch.setenv("DAVI_CACHE", str(new))
    from davi.model.paths import cache_dir
    assert cache_dir() == new and (new.stat().st_mode & 0o777) == 0o700
    new.chmod(0o777)
    with pytest.raises(ParameterError, match=r"writable by other users.*chmod go-w"):
        cache_dir()
    new.chmod(0o700)
    monkeypatch.setenv("DAVI_CACHE", str(tmp_path / "file"))
    (tmp_path / "file").write_text("x")
    with pytest.raises(ParameterError, match="is not a folder"):
        cache_dir()


def test_key_follows_the_sources_but_not_the_time_stepper(tmp_path):
    src = tmp_path / "mod.py"
    src.write_text("A = 1\n")
    k1, _ = cache.entry_key("t", {}, [src])
    src.write_text("A = 2\n")
    assert cache.entry_key("t", {}, [src])[0] != k1
    names = {p.name for p in cache.source_files("davi.model.craig_bampton")}
    assert {"craig_bampton.py", "fuselage.py"} <= names
    assert "simulate.py" not in names and "build.py" not in names
    scene = {p.name for p in cache.source_files("davi.model.scene")}
    assert {"scene.py", "build.py", "linear.py", "modes.py", "fuselage_body.py", "craig_bampton.py"} <= scene
    _, material = cache.entry_key("t", {}, [])
    assert set(material["versions"]) == {"exudyn", "ngsolve", "numpy", "scipy"}


def test_imports_found_in_every_nested_block_and_rescanned_after_an_edit(tmp_path):
    """The import scan walks statements only: imports inside functions, classes, if/else, try/except/
    finally, with, for/while and match blocks are found; a nested expression cannot hold one. An edit
    of the file is seen (the per-process memo is keyed on its modification time and size)."""
    src = tmp_path / "mod.py"
    src.write_text(textwrap.dedent("""
        from davi.model import params
        def f():
            from .linear import LinearPlant
            class C:
                import davi.model.loads
            if True:
                pass
            else:
                from davi.model.build import build
            try:
                from davi.model import modes
            except ImportError:
                from davi.model import results
            finally:
                from davi.model.cache import entry_key
            with open("x"):
                for _ in ():
                    while False:
                        from davi.model.sarib import x
            match 1:
                case 1:
                    from davi.model.travel import y
    """))
    found = cache._imports("davi.model.mod", src)
    assert found == {f"davi.model.{m}" for m in ("params", "linear", "loads", "build", "modes", "results", "cache",
                                                 "sarib", "travel")}
    src.write_text("import davi.model.equilibrium\n# longer than before\n")
    assert cache._imports("davi.model.mod", src) == {"davi.model.equilibrium"}


def test_import_scans_are_stored_by_file_contents(tmp_path, monkeypatch):
    """A new process reads the import scans stored in the cache folder instead of parsing the files
    again; an edited file (other contents) is parsed."""
    monkeypatch.setenv("DAVI_CACHE", str(tmp_path / "cache"))
    parsed, parse = [], cache._parse_imports
    monkeypatch.setattr(cache, "_parse_imports", lambda m, p: parsed.append(p.read_text()) or parse(m, p))

    def new_process():
        monkeypatch.setattr(cache, "_SCANS", {"scans": None, "added": False})
        monkeypatch.setattr(cache, "_IMPORTS", {})
    src = tmp_path / "mod.py"
    src.write_text("from davi.model import params\n")
    new_process()
    assert cache._imports("davi.model.mod", src) == {"davi.model.params"} and len(parsed) == 1
    cache._store_scans()
    new_process()
    assert cache._imports("davi.model.mod", src) == {"davi.model.params"} and len(parsed) == 1
    src.write_text("from davi.model import loads\n")
    assert cache._imports("davi.model.mod", src) == {"davi.model.loads"} and len(parsed) == 2


def test_two_processes_compute_once(tmp_path):
    script = textwrap.dedent(f"""
        import sys, time, numpy as np
        from davi.model import cache
        def compute():
            with open({str(tmp_path / 'calls')!r}, 'a') as fh:
                fh.write('x')
            time.sleep(1.5)
            return {{'x': np.arange(3)}}
        a = cache.get_or_compute('t', {{}}, [], compute, log=lambda m: None, folder={str(tmp_path / 'c')!r})
        print(a['x'].sum())
    """)
    procs = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=60)[0].strip() for p in procs]
    assert outs == ["3", "3"] and (tmp_path / "calls").read_text() == "x"
    leftovers = [p.name for p in (tmp_path / "c").iterdir() if p.name.endswith(".tmp")]
    assert leftovers == []


def test_damaged_and_planted_ffrf_entries_of_the_coarse_plant(coarse_plant, tmp_path, monkeypatch):
    """On the coarse reduction: a damaged FFRF interface and a planted damping entry are rebuilt."""
    from davi.model.fuselage_body import ffrf_interface
    red = coarse_plant.reduced
    ratio = red.params.damping_ratio
    for f in os.listdir(os.environ["DAVI_CACHE"]):  # a private cache holding this reduction only
        if f.startswith("fuselage-"):
            shutil.copy(os.path.join(os.environ["DAVI_CACHE"], f), tmp_path)
    monkeypatch.setenv("DAVI_CACHE", str(tmp_path))
    log = []
    cms, damping = ffrf_interface(red, ratio, log.append)
    ffrf = next(tmp_path.glob("ffrf-*.npz"))
    data = ffrf.read_bytes()
    ffrf.write_bytes(data[: len(data) // 3])
    damping_entry = next(tmp_path.glob("damping-*.npz"))
    entry = cache.Entry(tmp_path, "damping", damping_entry.stem.split("-", 1)[1])
    _plant_pickle(entry, tmp_path / "pwned", forge_manifest=True)
    log.clear()
    cms2, damping2 = ffrf_interface(red, ratio, log.append)
    assert not (tmp_path / "pwned").exists()
    assert any(str(ffrf) in m and "rebuilding" in m for m in log), log
    assert any(str(damping_entry) in m and "rebuilding" in m for m in log), log
    np.testing.assert_array_equal(damping2, damping)
    np.testing.assert_array_equal(cms2.mPsiTildePsi, cms.mPsiTildePsi)
    assert cms2.nODE2FFRFreduced == cms.nODE2FFRFreduced
