"""Craig-Bampton (Hurty) reduction of the fuselage FE model: offline step, cached on disk.

``reduce_fuselage(p)`` meshes the airframe (model/fuselage.py), imports it into an Exudyn
``FEMinterface`` and computes the RBE2 Craig-Bampton basis with one rigid interface per pad
(the six pads in ``fuselage.PADS`` order). The first interface (``fitting_FR``) is excluded
from the static modes: its rigid motion is the floating frame's, so the FFRF body adds the six
rigid-body coordinates back. The result is cached as plain arrays (model/cache.py: keyed on the
parameters, this module's and fuselage.py's source and the library versions; a damaged entry is
rebuilt) and a second call only loads them. Loaded, every mode is freed of its rigid translation,
so that the modal coordinates do not move the centre of mass (:func:`without_translation`).

``craig_bampton_check(red)`` compares the full FE free-free frequencies with those of the
reduced basis ``[Phi_rigid, Phi_CB]`` (what the FFRF body linearises to).
"""
from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import fuselage as fz
from . import cache
from .params_base import to_table
from .progress import heartbeat

CACHE_FORMAT = 2  # bump when the cached layout changes


@dataclass(frozen=True)
class ReducedFuselage:
    """Reduced fuselage; node indices are Exudyn FEM node numbers (0-based), shared by all arrays."""
    fem: object                          # exudyn.FEM.FEMinterface: nodes, sparse M/K, modeBasis['matrix'] (3 n_nodes, n_modes)
    params: fz.FuselageParams
    node_positions: np.ndarray           # (n_nodes, 3) reference positions [m], aircraft frame
    interfaces: dict[str, np.ndarray]    # pad name -> node indices of its RBE2 patch (top face), PADS order
    interface_weights: dict[str, np.ndarray]  # pad name -> surface-area weights (sum 1) of those nodes
    points: dict[str, int]               # sensor name -> node index
    snap_distance: dict[str, float]      # sensor name -> distance node - target [m]
    surface_faces: np.ndarray            # (n_tri, 3) outward triangles over node indices
    zone_mask: np.ndarray                # (n_nodes, len(ZONES)) bool, node belongs to an element of the zone
    mass: float                          # [kg]
    center_of_mass: np.ndarray           # (3,) [m]
    inertia: np.ndarray                  # (3, 3) about the centre of mass [kg m^2]
    cache_key: str

    zone_names = fz.ZONES

    @property
    def n_nodes(self) -> int:
        return len(self.node_positions)

    @property
    def modes(self) -> np.ndarray:
        """Craig-Bampton basis (3 n_nodes, n_modes): 6 x 5 static RBE2 modes (or ``interface_modes``
        characteristic constraint modes, model/interface_modes.py), then the fixed-interface eigenmodes,
        each less its rigid translation (:func:`without_translation`)."""
        return self.fem.modeBasis["matrix"]

    def zone_nodes(self, *zones: str) -> np.ndarray:
        """Bool (n_nodes,) mask of nodes belonging to any of ``zones``."""
        return self.zone_mask[:, [fz.ZONES.index(z) for z in zones]].any(axis=1)


SOURCES = "davi.model.craig_bampton"   # and what it imports (fuselage.py, params_base.py)


N_STATIC = 6 * (len(fz.PADS) - 1)   # static (interface) modes: 6 per pad but the first


def _inputs(p: fz.FuselageParams) -> dict:
    """Inputs of the mesh and Craig-Bampton step (the interface reduction is a later, own entry)."""
    table = to_table(p)
    table.pop("interface_modes")
    return {"fuselage": table, "layout": CACHE_FORMAT}


def _interface_inputs(p: fz.FuselageParams) -> dict:
    return {"reduction": cache.entry_key("fuselage", _inputs(p), cache.source_files(SOURCES))[0],
            "interface_modes": p.interface_modes}


def cache_key(p: fz.FuselageParams) -> str:
    """Key of the reduced basis: the parameters, the sources it depends on, the library versions."""
    if p.interface_modes:
        return cache.entry_key("interface", _interface_inputs(p), cache.source_files(SOURCES))[0]
    return cache.entry_key("fuselage", _inputs(p), cache.source_files(SOURCES))[0]


@contextlib.contextmanager
def quiet():
    """Silence Exudyn's and Netgen's console output (C and Python level) inside the block."""
    import exudyn as exu
    old_print = exu.config.printToConsole
    exu.config.printToConsole = False
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null, contextlib.redirect_stdout(null):
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        exu.config.printToConsole = old_print


def rigid_fields(positions: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """(3 n, 6) displacement fields of unit translations x, y, z and unit rotations about ``ref``."""
    n = len(positions)
    d = positions - ref
    phi = np.zeros((3 * n, 6))
    for k in range(3):
        phi[k::3, k] = 1.0
    phi[1::3, 3], phi[2::3, 3] = -d[:, 2], d[:, 1]
    phi[0::3, 4], phi[2::3, 4] = d[:, 2], -d[:, 0]
    phi[0::3, 5], phi[1::3, 5] = -d[:, 1], d[:, 0]
    return phi


def without_translation(basis: np.ndarray, M, positions: np.ndarray) -> np.ndarray:
    """``basis`` with its rigid translation removed, each column M-orthogonal to the three rigid
    translations: Ψ - T (Tᵀ M T)⁻¹ Tᵀ M Ψ.

    The span with the frame's rigid motion is the same (so are the free-free frequencies); the modal
    coordinates then leave the body's centre of mass where the frame puts it. That is the point at
    which Exudyn's ``LoadMassProportional`` applies an FFRF body's weight (its undeformed centre of
    mass, moved with the frame): with a basis that shifts the centre of mass (the Craig-Bampton modes
    about the first pad, 1.6 mm at 1 g) the weight acted off the true centre of mass, an inverted
    pendulum of that arm that made the free aircraft's roll and pitch unstable (0.08 s⁻¹ on coarse).
    """
    t = rigid_fields(positions, np.zeros(3))[:, :3]
    mt = np.asarray(M @ t)
    return basis - t @ np.linalg.solve(t.T @ mt, mt.T @ basis)


def mass_properties(M, positions: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Exact mass [kg], centre of mass (3,) [m] and inertia about it (3, 3) of the consistent M."""
    lumped = np.asarray(M[0::3, 0::3].sum(axis=0)).ravel()
    mass = float(lumped.sum())
    com = lumped @ positions / mass
    rot = rigid_fields(positions, com)[:, 3:]
    return mass, com, rot.T @ (M @ rot)


def _compute(p: fz.FuselageParams, log) -> tuple[object, dict]:
    """Mesh, import and reduce; returns (fem, metadata dict of plain arrays/lists)."""
    from exudyn.FEM import FEMinterface, HCBstaticModeSelection
    t0 = time.perf_counter()
    log(f"fuselage: meshing (maxh {p.mesh_size} m, order {p.mesh_order}) ...")
    with quiet(), heartbeat(log, "fuselage: meshing"):
        mesh, volumes = fz.mesh_fuselage(p)
        fem = FEMinterface()
        fem.ImportMeshFromNGsolve(mesh, materials=fz.zone_materials(p, volumes), boundaryNamesList=list(fz.PADS),
                                  meshOrder=p.mesh_order)
    mask = fz.node_zone_mask(mesh)
    log(f"fuselage: {fem.NumberOfNodes()} nodes, {len(fem.elements[0]['Tet4'])} tets ({time.perf_counter() - t0:.1f} s)")
    sets = {s["Name"]: s for s in fem.nodeSets}
    interfaces = {n: np.sort(np.asarray(sets[n]["NodeNumbers"], dtype=np.int64)) for n in fz.PADS}
    weights = {n: np.asarray(fem.GetNodeWeightsFromSurfaceAreas(interfaces[n])) for n in fz.PADS}
    log(f"fuselage: Craig-Bampton, 6 RBE2 interfaces + {p.n_eigen_modes} eigenmodes ...")
    with quiet(), heartbeat(log, "fuselage: Craig-Bampton reduction"):
        fem.ComputeHurtyCraigBamptonModes(
            boundaryNodesList=[interfaces[n] for n in fz.PADS], nEigenModes=p.n_eigen_modes,
            useSparseSolver=True, computationMode=HCBstaticModeSelection.RBE2,
            boundaryNodesWeights=[weights[n] for n in fz.PADS], timerTreshold=10 ** 12)
    pos = fem.GetNodePositionsAsArray()
    surface = np.asarray(fem.GetSurfaceTriangles(), dtype=np.int64)
    pad_idx, pad_dist = fz.pad_points(pos, interfaces)
    meta = {"interfaces": interfaces, "weights": weights, "points": pad_idx, "snap": pad_dist,
            "surface": surface, "zone_mask": mask, "volumes": volumes}
    log(f"fuselage: reduced to {fem.modeBasis['matrix'].shape[1]} modes ({time.perf_counter() - t0:.1f} s)")
    return fem, meta


def _csr_arrays(prefix: str, m) -> dict:
    m = m.tocsr()
    return {f"{prefix}_data": m.data, f"{prefix}_indices": m.indices, f"{prefix}_indptr": m.indptr,
            f"{prefix}_shape": np.array(m.shape)}


def _csr(prefix: str, a: dict):
    from scipy.sparse import csr_matrix
    return csr_matrix((a[f"{prefix}_data"], a[f"{prefix}_indices"], a[f"{prefix}_indptr"]),
                      shape=tuple(int(x) for x in a[f"{prefix}_shape"]))


def _to_arrays(fem, meta: dict) -> dict:
    """Everything the reduced fuselage needs, as plain arrays (no pickled Exudyn objects)."""
    trigs6 = fem.GetSurfaceTriangles6()
    arrays = {"positions": fem.GetNodePositionsAsArray(), "modes": fem.modeBasis["matrix"],
              "eigenvalues": np.asarray(fem.eigenValues, dtype=float),
              "surface": meta["surface"], "surface6": np.asarray(trigs6, dtype=np.int64).reshape(-1, 6),
              "zone_mask": meta["zone_mask"],
              "names": cache.json_array({"points": meta["points"], "snap": meta["snap"],
                                         "volumes": meta["volumes"], "mode_type": str(fem.modeBasis["type"])})}
    arrays |= _csr_arrays("M", fem.GetMassMatrix()) | _csr_arrays("K", fem.GetStiffnessMatrix())
    for n in fz.PADS:
        arrays[f"interface_{n}"], arrays[f"weights_{n}"] = meta["interfaces"][n], meta["weights"][n]
    return arrays


def _from_arrays(a: dict) -> tuple[object, dict]:
    """(FEMinterface holding nodes, M, K, surface and the mode basis, metadata) from plain arrays."""
    from exudyn.FEM import FEMinterface
    names = cache.from_json(a["names"])
    fem = FEMinterface()
    fem.nodes = {"Position": a["positions"]}
    fem.massMatrix, fem.stiffnessMatrix = _csr("M", a), _csr("K", a)
    surface = {"Name": "meshSurface", "Trigs": a["surface"]}
    if len(a["surface6"]):
        surface["Trigs6"] = a["surface6"]
    fem.surface = [surface]
    fem.modeBasis = {"matrix": a["modes"], "type": names["mode_type"]}
    fem.eigenValues = a["eigenvalues"]
    meta = {"surface": a["surface"], "zone_mask": a["zone_mask"], "points": names["points"],
            "snap": names["snap"], "volumes": names["volumes"],
            "interfaces": {n: a[f"interface_{n}"].astype(np.int64) for n in fz.PADS},
            "weights": {n: a[f"weights_{n}"] for n in fz.PADS}}
    return fem, meta


def reduce_fuselage(p: fz.FuselageParams, cache_dir: Path | None = None, log=print,
                    points_file: Path | None = None) -> ReducedFuselage:
    """Reduced fuselage for ``p``, from the cache (model/cache.py) when present. The named points
    (data/sensors.toml, or ``points_file``) snap to the surface nodes after the cache: they are not
    part of its key, and moving one needs no new mesh or reduction."""
    arrays = cache.get_or_compute("fuselage", _inputs(p), cache.source_files(SOURCES),
                                  lambda: _to_arrays(*_compute(p, log)), log=log, folder=cache_dir)
    fem, meta = _from_arrays(arrays)
    if p.interface_modes:
        fem.modeBasis = {"matrix": _interface_basis(p, fem, cache_dir, log), "type": fem.modeBasis["type"]}
    pos = fem.GetNodePositionsAsArray()
    fem.modeBasis = {"matrix": without_translation(fem.modeBasis["matrix"], fem.GetMassMatrix(), pos),
                     "type": fem.modeBasis["type"]}
    mass, com, inertia = mass_properties(fem.GetMassMatrix(), pos)
    named, dist = fz.snap_points(pos, meta["zone_mask"], np.unique(meta["surface"]), fz.point_targets(points_file))
    pads = {k: int(v) for k, v in meta["points"].items() if k in fz.PADS}
    return ReducedFuselage(
        fem=fem, params=p, node_positions=pos, interfaces=meta["interfaces"], interface_weights=meta["weights"],
        points=named | pads, snap_distance=dist | {k: v for k, v in meta["snap"].items() if k in fz.PADS},
        surface_faces=meta["surface"], zone_mask=meta["zone_mask"], mass=mass, center_of_mass=com,
        inertia=inertia, cache_key=cache_key(p))


def _interface_basis(p: fz.FuselageParams, fem, cache_dir: Path | None, log) -> np.ndarray:
    """The Craig-Bampton basis with its static modes replaced by ``p.interface_modes`` CC modes (cached)."""
    from .interface_modes import interface_reduced_basis

    def compute():
        log(f"fuselage: interface reduction to {p.interface_modes} of {N_STATIC} characteristic constraint modes")
        basis, freq = interface_reduced_basis(fem.GetStiffnessMatrix(), fem.GetMassMatrix(), fem.modeBasis["matrix"],
                                              N_STATIC, p.interface_modes)
        return {"modes": basis, "cc_hz": freq}
    return cache.get_or_compute("interface", _interface_inputs(p), cache.source_files(SOURCES), compute,
                                log=log, folder=cache_dir)["modes"]


def full_free_free_hz(K, M, f_max_hz: float, n_start: int = 24) -> np.ndarray:
    """All full-FE free-free frequencies [Hz] up to above ``f_max_hz`` (rigid modes included, ~0)."""
    from scipy.sparse.linalg import eigsh
    sigma = -(2 * np.pi * 1.0) ** 2  # shift below zero: K - sigma M is regular despite the rigid modes
    k = 6 + n_start
    while True:
        w2 = np.sort(eigsh(K, k=k, M=M, sigma=sigma, which="LM", return_eigenvectors=False))
        f = np.sqrt(np.abs(w2)) / (2 * np.pi)
        if f[-1] > f_max_hz or k >= K.shape[0] - 1:
            return f
        k = min(int(1.6 * k), K.shape[0] - 1)


def free_free_matrices(red: ReducedFuselage) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(K, M, basis) of the floating body in [6 rigid fields about the centre of mass, CB modes]:
    what the FFRF body linearises to (its frame coordinates are a linear change of the first six)."""
    phi = np.hstack([rigid_fields(red.node_positions, red.center_of_mass), red.modes])
    K, M = red.fem.GetStiffnessMatrix(), red.fem.GetMassMatrix()
    kr, mr = phi.T @ (K @ phi), phi.T @ (M @ phi)
    return 0.5 * (kr + kr.T), 0.5 * (mr + mr.T), phi


def reduced_free_free(red: ReducedFuselage) -> tuple[np.ndarray, np.ndarray]:
    """Free-free modes of the basis [Phi_rigid, Phi_CB]: (frequencies [Hz] (n,), shapes (3 n_nodes, n))."""
    from scipy.linalg import eigh
    kr, mr, phi = free_free_matrices(red)
    w2, q = eigh(kr, mr)
    return np.sqrt(np.abs(w2)) / (2 * np.pi), phi @ q


def energy_fraction(M, shapes: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Share of the modal kinetic energy u^T M u carried by ``nodes`` (bool (n_nodes,)) per shape column."""
    e = (shapes * (M @ shapes)).reshape(-1, 3, shapes.shape[1]).sum(axis=1)  # (n_nodes, n_shapes)
    return e[nodes].sum(axis=0) / e.sum(axis=0)


def craig_bampton_check(red: ReducedFuselage, f_max_hz: float = 40.0, cache_dir: Path | None = None,
                        log=print) -> dict:
    """Full FE vs reduced free-free frequencies below ``f_max_hz`` (cached JSON).

    Returns ``{"full_hz", "reduced_hz", "rel_error", "max_rel_error", "rigid_hz",
    "nose_energy_fraction", "boom_energy_fraction"}``; the lists are the elastic modes below
    ``f_max_hz`` of the full model, reduced ones paired by order; the fractions (kinetic energy in
    the cockpit zones x < 2.0, resp. boom + tail) belong to the reduced modes.
    """
    def compute():
        return {"check": cache.json_array(_check(red, f_max_hz, log))}
    arrays = cache.get_or_compute("cb-check", {"reduction": red.cache_key, "f_max_hz": f_max_hz},
                                  cache.source_files(SOURCES), compute, log=log, folder=cache_dir)
    return cache.from_json(arrays["check"])


def _check(red: ReducedFuselage, f_max_hz: float, log) -> dict:
    t0 = time.perf_counter()
    log(f"fuselage: full FE free-free eigenvalues ({3 * red.n_nodes} dof) ...")
    K, M = red.fem.GetStiffnessMatrix(), red.fem.GetMassMatrix()
    with heartbeat(log, "fuselage: full FE eigenvalues"):
        full = full_free_free_hz(K, M, f_max_hz)
    f_red, shapes = reduced_free_free(red)
    elastic_full, n = full[6:], int(np.sum(full[6:] < f_max_hz))
    elastic_red, shapes = f_red[6:6 + n], shapes[:, 6:6 + n]
    rel = np.abs(elastic_red - elastic_full[:n]) / elastic_full[:n]
    out = {"full_hz": elastic_full[:n].tolist(), "reduced_hz": elastic_red.tolist(), "rel_error": rel.tolist(),
           "max_rel_error": float(rel.max(initial=0.0)), "rigid_hz": full[:6].tolist(),
           "first_full_elastic_hz": float(elastic_full[0]),
           "nose_energy_fraction": energy_fraction(M, shapes, red.zone_nodes("cockpit", "cockpit_joint")).tolist(),
           "boom_energy_fraction": energy_fraction(M, shapes, red.zone_nodes("boom", "tail")).tolist(),
           "f_max_hz": f_max_hz}
    log(f"fuselage: check done, max CB error {100 * out['max_rel_error']:.3f} % ({time.perf_counter() - t0:.1f} s)")
    return out
