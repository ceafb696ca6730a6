"""Reader and validator of the artifacts the viewer shows (the contract with ``davi.model``).

Coordinates: aircraft frame, x aft (nose at x = 0), y right, z up, metres.
``n`` is the number of ODE2 coordinates of the linearised multibody model.
Everything that moves is stored as rest positions plus a linear map ``C`` from
the coordinate vector ``q`` (n,) to displacements, so a mode shape or a time
sample ``q`` gives the deformed geometry as ``rest + C @ q`` (rows of every
``C`` are ordered x0, y0, z0, x1, ...).

Scene file ``scene_<preset>.npz`` (``np.savez``, ``allow_pickle=False``,
strings as numpy unicode arrays):

====================== ================ ======== ==================================
key                    shape            dtype    meaning
====================== ================ ======== ==================================
format                 ()               str      "davi-scene-1"
mesh_hash              ()               str      identifies the fuselage mesh
fuselage_vertices      (Nv, 3)          float    rest positions [m]
fuselage_faces         (Nf, 3)          int      triangles, outward winding
fuselage_C             (3 Nv, n)        float    displacement map
body_vertices          (Nb, 3)          float    all rigid bodies as one mesh [m]
body_faces             (Nbf, 3)         int      triangles
body_C                 (3 Nb, n)        float    displacement map
body_part              (Nbf,)           int      face -> index into body_names
body_names             (Np,)            str      gearbox, hub, arms, bob masses, ...
body_colors            (Np, 3)          uint8    RGB per part
line_points            (Nl, 2, 3)       float    rest endpoints of springs/struts [m]
line_C                 (6 Nl, n)        float    line0 end0 xyz, line0 end1 xyz, ...
line_names             (Nl,)            str
sensor_names           (Ns,)            str
sensor_positions       (Ns, 3)          float    [m]
sensor_C               (3 Ns, n)        float
sensor_zones           (Ns,)            str      cockpit, cabin, fitting, nose, ...
frequencies_hz         (Nm,)            float    ascending [Hz]
mode_shapes            (n, Nm)          float    eigenvectors (any scaling)
mode_descriptions      (Nm,)            str      one line per mode
tf_freq_hz             (Nt,)            float    [Hz]
tf_transmissibility    (Nt,)            float    |F transmitted| / |F hub|, passive
tf_accelerance         (Nt,)            float    mean cabin accelerance [m/s^2/N]
antiresonance_hz       ()               float    [Hz]
plant_hash             ()               str      optional: identifies the plant parameters
====================== ================ ======== ==================================

Result file ``<label>.npz`` (one per run, in a results folder):

====================== ================ ======== ==================================
format                 ()               str      "davi-result-1"
meta                   ()               str      JSON: label, mesh_hash, preset,
                                                 n_coordinates (at least); plant_hash,
                                                 parameters_hash, code_version (optional)
time                   (T,)             float    [s]
q                      (T, n)           float    coordinate displacements
qdd_second_moment      (n, n)           float    mean over the run of qdd qdd^T
actuator_force         (T, 4)           float    [N]
actuator_names         (4,)             str      FR, FL, RR, RL
error_signals          (T, E)           float    [m/s^2] (E may be 0)
error_sensor_names     (E,)             str
sensor_acc             (T, Ns, 3)       float    [m/s^2]
sensor_names           (Ns,)            str
====================== ================ ======== ==================================

"float" accepts any floating dtype and "int" any integer dtype (they are cast
to float64/float32 and int32 on reading); every other mismatch, a missing key,
an unreadable file or a result that does not belong to the scene raises
:class:`ArtifactError` naming the file and the key.
"""
from __future__ import annotations

import dataclasses
import json
import zipfile
from pathlib import Path

import numpy as np

SCENE_FORMAT = "davi-scene-1"
RESULT_FORMAT = "davi-result-1"

# key -> (dtype kind, shape; ints are fixed, strings are named dims, "3*Nv" multiplies)
SCENE_SPEC: dict[str, tuple[str, tuple]] = {
    "format": ("str", ()),
    "mesh_hash": ("str", ()),
    "fuselage_vertices": ("float", ("Nv", 3)),
    "fuselage_faces": ("int", ("Nf", 3)),
    "fuselage_C": ("float", ("3*Nv", "n")),
    "body_vertices": ("float", ("Nb", 3)),
    "body_faces": ("int", ("Nbf", 3)),
    "body_C": ("float", ("3*Nb", "n")),
    "body_part": ("int", ("Nbf",)),
    "body_names": ("str", ("Np",)),
    "body_colors": ("uint8", ("Np", 3)),
    "line_points": ("float", ("Nl", 2, 3)),
    "line_C": ("float", ("6*Nl", "n")),
    "line_names": ("str", ("Nl",)),
    "sensor_names": ("str", ("Ns",)),
    "sensor_positions": ("float", ("Ns", 3)),
    "sensor_C": ("float", ("3*Ns", "n")),
    "sensor_zones": ("str", ("Ns",)),
    "frequencies_hz": ("float", ("Nm",)),
    "mode_shapes": ("float", ("n", "Nm")),
    "mode_descriptions": ("str", ("Nm",)),
    "tf_freq_hz": ("float", ("Nt",)),
    "tf_transmissibility": ("float", ("Nt",)),
    "tf_accelerance": ("float", ("Nt",)),
    "antiresonance_hz": ("float", ()),
}

RESULT_SPEC: dict[str, tuple[str, tuple]] = {
    "format": ("str", ()),
    "meta": ("str", ()),
    "time": ("float", ("T",)),
    "q": ("float", ("T", "n")),
    "qdd_second_moment": ("float", ("n", "n")),
    "actuator_force": ("float", ("T", 4)),
    "actuator_names": ("str", (4,)),
    "error_signals": ("float", ("T", "E")),
    "error_sensor_names": ("str", ("E",)),
    "sensor_acc": ("float", ("T", "Ns", 3)),
    "sensor_names": ("str", ("Ns",)),
}

_CASTS = {"float": np.float64, "int": np.int32, "uint8": np.uint8, "str": str}
_KINDS = {"float": "f", "int": "iu", "uint8": "u", "str": "U"}
_FLOAT32_KEYS = {"fuselage_C", "body_C", "line_C", "sensor_C", "q"}


class ArtifactError(ValueError):
    """A scene or result file that cannot be shown; the message names the file and the key."""


class _ArrayAttributes:
    """Arrays of a validated file readable as attributes (``scene.fuselage_C``)."""

    def __getattr__(self, key: str):
        try:
            return self.__dict__["arrays"][key]
        except KeyError:
            raise AttributeError(key) from None


@dataclasses.dataclass(frozen=True)
class Scene(_ArrayAttributes):
    """A validated scene file: every key of :data:`SCENE_SPEC` as an attribute."""

    path: Path
    arrays: dict

    @property
    def n(self) -> int:
        """Number of ODE2 coordinates."""
        return int(self.arrays["mode_shapes"].shape[0])


@dataclasses.dataclass(frozen=True)
class Result(_ArrayAttributes):
    """A validated result file; ``meta`` is the decoded JSON, ``label`` its display name."""

    path: Path
    arrays: dict
    meta: dict
    note: str = ""          # why only part of the run is shown (a stopped run), else ""

    @property
    def label(self) -> str:
        return str(self.meta["label"])

    @property
    def rms_ok(self) -> bool:
        """The second moment is finite (a stopped run's may not be): an RMS map can be drawn."""
        return bool(np.all(np.isfinite(self.arrays["qdd_second_moment"])))


def _read_npz(path: Path) -> dict:
    """All arrays of an npz file, or ArtifactError if missing, truncated or pickled."""
    if not path.is_file():
        raise ArtifactError(f"{path}: no such file")
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except PermissionError:
        raise ArtifactError(f"{path}: not readable (permissions)") from None
    except ValueError as exc:
        if "allow_pickle" in str(exc) or "pickled" in str(exc):
            raise ArtifactError(f"{path}: holds pickled Python objects, which davi never writes; refused "
                                "(loading them could run code): delete the file or rebuild it") from None
        raise ArtifactError(f"{path}: not a davi npz file ({exc})") from None
    except (OSError, EOFError, zipfile.BadZipFile, KeyError) as exc:
        raise ArtifactError(f"{path}: unreadable or damaged npz ({type(exc).__name__}: {exc}); "
                            "rebuild it (davi-model scene, davi-simulate)") from None


def _dim_value(dim, dims: dict, key: str, path: Path, actual: int):
    """Resolve one symbolic dimension; binds free names on first use."""
    if isinstance(dim, int):
        return dim
    factor, _, name = dim.rpartition("*")
    factor = int(factor) if factor else 1
    if name not in dims:
        if actual % factor:
            raise ArtifactError(f"{path}: key '{key}': size {actual} is not a multiple of {factor}")
        dims[name] = actual // factor
    return factor * dims[name]


def _check_layout(path: Path, key: str, kind: str, shape: tuple, dtype: np.dtype, actual: tuple,
                  dims: dict) -> None:
    """Check one array's dtype and shape (from its data or only its .npy header) against its spec."""
    if dtype.kind not in _KINDS[kind] or (kind == "uint8" and dtype != np.uint8):
        raise ArtifactError(f"{path}: key '{key}': expected dtype {kind}, got {dtype}")
    if len(actual) != len(shape):
        raise ArtifactError(
            f"{path}: key '{key}': expected {len(shape)} dimensions {shape}, got shape {actual}")
    want = tuple(_dim_value(d, dims, key, path, a) for d, a in zip(shape, actual))
    if want != tuple(actual):
        raise ArtifactError(
            f"{path}: key '{key}': expected shape {shape} = {want}, got {tuple(actual)}")


def _check_key(path: Path, raw: dict, key: str, kind: str, shape: tuple, dims: dict, finite: bool = True):
    """Validate one array against its spec and return it cast to the reading dtype
    (``finite``: refuse NaN and inf in a float array)."""
    if key not in raw:
        raise ArtifactError(f"{path}: missing key '{key}'")
    arr = raw[key]
    _check_layout(path, key, kind, shape, arr.dtype, arr.shape, dims)
    if kind == "str":
        return str(arr) if arr.ndim == 0 else [str(s) for s in arr]
    if kind == "float" and arr.ndim == 0:
        value = float(arr)
    else:
        dtype = np.float32 if key in _FLOAT32_KEYS else _CASTS[kind]
        value = np.ascontiguousarray(arr, dtype=dtype)
    if finite and kind == "float" and not np.all(np.isfinite(value)):
        raise ArtifactError(f"{path}: key '{key}': contains NaN or infinite values")
    return value


def _validate(path: Path, raw: dict, spec: dict, fmt: str, first: str,
              may_be_infinite: tuple = ()) -> tuple[dict, dict]:
    """Check all keys of ``spec``, key ``first`` first (it fixes n); returns (arrays, dims).
    The keys ``may_be_infinite`` may hold NaN or inf (the caller deals with them)."""
    dims: dict[str, int] = {}
    out = {"format": _check_key(path, raw, "format", *spec["format"], dims)}
    if out["format"] != fmt:
        raise ArtifactError(f"{path}: key 'format': expected '{fmt}', got '{out['format']}'")
    for key in [first] + [k for k in spec if k not in (first, "format")]:
        out[key] = _check_key(path, raw, key, *spec[key], dims, finite=key not in may_be_infinite)
    return out, dims


def load_scene(path: str | Path) -> Scene:
    """Read and validate a scene file (see module docstring); raises ArtifactError."""
    path = Path(path)
    raw = _read_npz(path)
    arrays, dims = _validate(path, raw, SCENE_SPEC, SCENE_FORMAT, "mode_shapes")
    if "plant_hash" in raw:            # optional: scenes written before it lack it
        arrays["plant_hash"] = _check_key(path, raw, "plant_hash", "str", (), dims)
    for key, faces, count in (("fuselage_faces", arrays["fuselage_faces"], dims["Nv"]),
                              ("body_faces", arrays["body_faces"], dims["Nb"])):
        if faces.size and (faces.min() < 0 or faces.max() >= count):
            raise ArtifactError(f"{path}: key '{key}': vertex index outside 0..{count - 1}")
    part = arrays["body_part"]
    if part.size and (part.min() < 0 or part.max() >= dims["Np"]):
        raise ArtifactError(f"{path}: key 'body_part': index outside 0..{dims['Np'] - 1}")
    if np.any(np.diff(arrays["frequencies_hz"]) < 0):
        raise ArtifactError(f"{path}: key 'frequencies_hz': not ascending")
    return Scene(path=path, arrays=arrays)


META_FIELDS = {"label": str, "mesh_hash": str, "preset": str, "n_coordinates": int}


def _decode_meta(path: Path, text: str) -> dict:
    """The result's meta JSON; its required fields (:data:`META_FIELDS`) checked for type."""
    try:
        meta = json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ArtifactError(f"{path}: key 'meta': not valid JSON ({exc})") from None
    if not isinstance(meta, dict):
        raise ArtifactError(f"{path}: key 'meta': expected a JSON object")
    for field, kind in META_FIELDS.items():
        if field not in meta:
            raise ArtifactError(f"{path}: key 'meta': missing field '{field}'")
        value = meta[field]
        if not isinstance(value, kind) or isinstance(value, bool) or (kind is int and value < 0):
            want = "an integer >= 0" if kind is int else "a string"
            raise ArtifactError(f"{path}: key 'meta': field '{field}' = {value!r}: expected {want}")
    return meta


SMALL_KEYS = ("format", "meta")   # scalar strings a listing reads whole


def _read_headers(path: Path) -> dict:
    """{key: (dtype, shape)} of every array of an npz file from the .npy headers alone, and
    {key: value} of its scalar strings :data:`SMALL_KEYS`; ArtifactError if unreadable."""
    try:
        with zipfile.ZipFile(path) as archive:
            out, small = {}, {}
            for info in archive.infolist():
                key = info.filename.removesuffix(".npy")
                with archive.open(info) as fh:
                    version = np.lib.format.read_magic(fh)
                    read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                            else np.lib.format.read_array_header_2_0)
                    shape, _, dtype = read(fh)
                out[key] = (dtype, shape)
                if key in SMALL_KEYS and shape == () and dtype.kind == "U":
                    with archive.open(info) as fh:
                        small[key] = np.lib.format.read_array(fh, allow_pickle=False)
    except FileNotFoundError:
        raise ArtifactError(f"{path}: no such file") from None
    except PermissionError:
        raise ArtifactError(f"{path}: not readable (permissions)") from None
    except (OSError, EOFError, ValueError, zipfile.BadZipFile, zipfile.LargeZipFile) as exc:
        raise ArtifactError(f"{path}: unreadable or damaged npz ({type(exc).__name__}: {exc}); "
                            "rebuild it (davi-simulate)") from None
    if any(dtype.hasobject for dtype, _ in out.values()):
        raise ArtifactError(f"{path}: holds pickled Python objects, which davi never writes; refused")
    return out, small


@dataclasses.dataclass(frozen=True)
class ResultHeader:
    """What the list of results needs of a file, read without its arrays: meta and shapes."""

    path: Path
    meta: dict
    n_samples: int

    @property
    def label(self) -> str:
        return str(self.meta["label"])


def read_result_header(path: str | Path, scene: Scene | None = None) -> ResultHeader:
    """Check a result file's format, meta and every array's dtype and shape from the .npy headers
    (the arrays are not read); with ``scene``, also that it belongs to the scene."""
    path = Path(path)
    headers, small = _read_headers(path)
    dims: dict[str, int] = {}
    for key in ["format", "meta", "q"] + [k for k in RESULT_SPEC if k not in ("q", "format", "meta")]:
        if key not in headers:
            raise ArtifactError(f"{path}: missing key '{key}'")
        _check_layout(path, key, *RESULT_SPEC[key], *headers[key], dims)
        if key == "meta":                 # both scalar strings: read with the headers
            fmt, text = str(small["format"]), str(small["meta"])
            if fmt != RESULT_FORMAT:
                raise ArtifactError(f"{path}: key 'format': expected '{RESULT_FORMAT}', got '{fmt}'")
    meta = _decode_meta(path, text)
    _check_coordinates(path, meta, dims["n"])
    header = ResultHeader(path=path, meta=meta, n_samples=dims["T"])
    if scene is not None:
        check_matches(header, scene, dims["n"])
    return header


def _check_coordinates(path: Path, meta: dict, n: int) -> None:
    if meta["n_coordinates"] != n:
        raise ArtifactError(f"{path}: key 'meta': n_coordinates = {meta['n_coordinates']} "
                            f"but 'q' has {n} columns")


HISTORY_KEYS = ("time", "q", "actuator_force", "error_signals", "sensor_acc")
OPTIONAL_RESULT_KEYS = {"stat.mean_square.sensor_acc": ("float", ("Ns", 3))}


def finite_samples(arrays: dict) -> int:
    """Number of leading time samples in which every history is finite (a stopped run may store
    NaN or inf past its stop point)."""
    ok = np.ones(len(arrays["time"]), dtype=bool)
    for key in HISTORY_KEYS:
        a = arrays[key]
        ok &= np.isfinite(a.reshape(len(a), -1)).all(axis=1)
    return len(ok) if ok.all() else int(np.argmin(ok))


def load_result(path: str | Path, scene: Scene | None = None) -> Result:
    """Read and validate a result file; with ``scene``, also check it belongs to that scene.

    A run whose histories turn NaN or inf (a stopped run) is cut to its finite part; ``note``
    says so. Its second moment may then be non-finite: ``Result.rms_ok`` is False."""
    path = Path(path)
    raw = _read_npz(path)
    arrays, dims = _validate(path, raw, RESULT_SPEC, RESULT_FORMAT, "q",
                             may_be_infinite=HISTORY_KEYS + ("qdd_second_moment",))
    for key, spec in OPTIONAL_RESULT_KEYS.items():
        if key in raw:
            arrays[key] = _check_key(path, raw, key, *spec, dims, finite=False)
    meta = _decode_meta(path, arrays["meta"])
    _check_coordinates(path, meta, dims["n"])
    keep, note = finite_samples(arrays), ""
    if keep < dims["T"]:
        if keep == 0:
            raise ArtifactError(f"{path}: key 'time': no sample in which every history is finite")
        for key in HISTORY_KEYS:
            arrays[key] = arrays[key][:keep]
        note = (f"{meta.get('status', 'stopped')}; shown: its finite part, "
                f"t = {arrays['time'][0]:.3f} to {arrays['time'][-1]:.3f} s")
    result = Result(path=path, arrays=arrays, meta=meta, note=note)
    if scene is not None:
        check_matches(result, scene, dims["n"])
    return result


def check_matches(result, scene: Scene, n: int) -> None:
    """Raise ArtifactError if the result (a Result or ResultHeader with ``n`` coordinates) was
    not computed on the scene's model."""
    path = result.path
    if result.meta["mesh_hash"] != scene.mesh_hash:
        raise ArtifactError(f"{path}: key 'meta': mesh_hash '{result.meta['mesh_hash']}' does not "
                            f"match the scene's '{scene.mesh_hash}' ({scene.path})")
    if n != scene.n:
        raise ArtifactError(f"{path}: key 'q': {n} coordinates, the scene has {scene.n}")
    n_vertices = result.meta.get("n_fuselage_vertices")
    if n_vertices is not None and n_vertices != len(scene.fuselage_vertices):
        raise ArtifactError(f"{path}: key 'meta': n_fuselage_vertices = {n_vertices}, "
                            f"the scene has {len(scene.fuselage_vertices)}")


def other_plant(result: Result, scene: Scene) -> str | None:
    """A warning when ``result`` was computed on another plant than the scene's (``plant_hash``:
    fuselage, suspension, actuator, flight state), None when they match or one of them predates it."""
    ours, theirs = scene.arrays.get("plant_hash"), result.meta.get("plant_hash")
    if ours is None or theirs is None or str(ours) == theirs:
        return None
    return (f"{result.path}: computed on another plant (plant_hash {theirs}, the scene's {ours}): shown, "
            "but drawn on this scene's plant; start davi-view with the run's --params")
