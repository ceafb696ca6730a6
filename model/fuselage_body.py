"""The Craig-Bampton fuselage as an Exudyn ObjectFFRFreducedOrder body, with modal damping.

The reduced data (``ReducedFuselage`` from :mod:`fuselage`/:mod:`craig_bampton`) is offline;
here it becomes the FFRF body interface (cached), gets the modal damping of the seed's
eqs. (4)-(6) and is added to an Exudyn system with rigid markers on its pads and
acceleration sensors on its named points.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla


RIGID_FIELDS = 6


@dataclass(frozen=True)
class FuselageHandles:
    body: object                     # Exudyn ObjectIndex of the ObjectFFRFreducedOrder
    node_rigid: object               # NodeIndex of the reference frame (Rxyz)
    node_modal: object               # NodeIndex of the modal coordinates (NodeGenericODE2)
    markers: dict                    # pad name -> MarkerIndex (MarkerSuperElementRigid)
    marker_nodes: dict               # pad name -> mesh node indices of that marker
    attach_points: dict              # pad name -> (3,) mean of the marker nodes [m]
    sensors: dict                    # point name -> SensorIndex (global acceleration)
    n_modes: int


def modal_damping(m: np.ndarray, k: np.ndarray, ratio: float) -> np.ndarray:
    """Seed eqs. (4)-(6): D = M Φ diag(2 ξ ω) Φᵀ M over the elastic free-free modes (mass-normalised Φ).

    Rigid-body motion (frame coordinates, modal coordinates zero) is undamped, so D has zero
    frame rows/columns and only its modal block is returned, shape (n_modes, n_modes).
    """
    w2, phi = sla.eigh(k, m)
    elastic = w2 > 1e-6 * max(w2.max(), 1.0)
    phi_e, omega = phi[:, elastic], np.sqrt(w2[elastic])
    mphi = m @ phi_e
    d = mphi @ np.diag(2 * ratio * omega) @ mphi.T
    frame_part = np.abs(d[:RIGID_FIELDS]).max()
    if frame_part > 1e-6 * np.abs(d).max():
        raise RuntimeError(f"fuselage modal damping acts on rigid-body motion ({frame_part:.3g}); "
                           "the Craig-Bampton basis must exclude rigid-body motion")
    return d[RIGID_FIELDS:, RIGID_FIELDS:]


SOURCES = "davi.model.fuselage_body"   # and what it imports (craig_bampton.py, fuselage.py, ...)


def _interface_arrays(cms) -> dict:
    data = cms.GetDictionary()
    if data.pop("postProcessingModes"):
        raise RuntimeError("the FFRF interface has post-processing modes, which the cache does not store")
    data["rigidBodyNodeType"] = np.array(str(data["rigidBodyNodeType"]))
    return {k: np.asarray(v) for k, v in data.items()}


def _interface_from_arrays(a: dict):
    """The interface from plain arrays, as Exudyn's own loader sets it up (without unpickling)."""
    from exudyn.FEM import ObjectFFRFreducedOrderInterface
    cms = ObjectFFRFreducedOrderInterface()
    cms.SetWithDictionary({**a, "rigidBodyNodeType": str(a["rigidBodyNodeType"]), "postProcessingModes": {}})
    cms.massMatrixFFRFreduced = np.zeros((cms.nODE2FFRFreduced, cms.nODE2FFRFreduced))
    cms.massMatrixFFRFreduced[0:3, 0:3] = cms.Mtt
    cms.massMatrixFFRFreduced[cms.nODE2rigid:, cms.nODE2rigid:] = cms.massMatrixReduced
    return cms


def ffrf_interface(reduced, damping_ratio: float, log=print):
    """The ObjectFFRFreducedOrderInterface of the fuselage (Rxyz frame node) and its modal damping,
    both cached as plain arrays (model/cache.py)."""
    from exudyn.FEM import ObjectFFRFreducedOrderInterface
    from . import cache
    from .craig_bampton import free_free_matrices
    sources = cache.source_files(SOURCES)

    def interface():
        from .progress import heartbeat
        log("fuselage: building the FFRF body interface (once per mesh)")
        with heartbeat(log, "fuselage: FFRF body interface"):
            cms = ObjectFFRFreducedOrderInterface(reduced.fem, rigidBodyNodeType="NodeType.RotationRxyz")
        return _interface_arrays(cms)

    def damping():
        k, m, _ = free_free_matrices(reduced)
        return {"damping": modal_damping(m, k, damping_ratio)}
    cms = _interface_from_arrays(cache.get_or_compute("ffrf", {"reduction": reduced.cache_key}, sources,
                                                      interface, log=log))
    d = cache.get_or_compute("damping", {"reduction": reduced.cache_key, "ratio": damping_ratio}, sources,
                             damping, log=log)
    return cms, d["damping"]


def marker_nodes(positions: np.ndarray, patch: np.ndarray, count: int = 4) -> np.ndarray:
    """A few patch nodes spread over an RBE2 patch (nearest to its bounding-box corners).

    The patch moves rigidly in the Craig-Bampton basis, so a marker on these nodes gives the
    same motion as one on all of them at a fraction of the cost per step.
    """
    pts = positions[patch]
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    corners = [np.array([a, b, (lo[2] + hi[2]) / 2]) for a in (lo[0], hi[0]) for b in (lo[1], hi[1])]
    chosen = []
    for c in corners[:count]:
        order = np.argsort(np.linalg.norm(pts - c, axis=1))
        chosen.append(next(int(patch[i]) for i in order if int(patch[i]) not in chosen))
    return np.array(chosen)


def add_fuselage(mbs, exu, reduced, damping_ratio: float, log=print) -> FuselageHandles:
    """Add the fuselage FFRF body (frame at the global origin), pad markers and point sensors."""
    import exudyn.itemInterface as eii
    cms, damping = ffrf_interface(reduced, damping_ratio, log)
    items = cms.AddObjectFFRFreducedOrder(mbs, positionRef=[0.0, 0.0, 0.0], name="fuselage")
    body = items["oFFRFreducedOrder"]
    mc = exu.MatrixContainer()
    mc.SetWithDenseMatrix(damping, useDenseMatrix=False)
    mbs.SetObjectParameter(body, "dampingMatrixReduced", mc)
    positions = reduced.node_positions
    markers, attach, chosen = {}, {}, {}
    for name, patch in reduced.interfaces.items():
        nodes = chosen[name] = marker_nodes(positions, np.asarray(patch))
        attach[name] = positions[nodes].mean(axis=0)
        markers[name] = mbs.AddMarker(eii.MarkerSuperElementRigid(
            bodyNumber=body, offset=[0.0, 0.0, 0.0], meshNodeNumbers=[int(i) for i in nodes],
            weightingFactors=[1.0 / len(nodes)] * len(nodes)))
    sensors = {name: mbs.AddSensor(eii.SensorSuperElement(
        bodyNumber=body, meshNodeNumber=int(node), storeInternal=True,
        outputVariableType=exu.OutputVariableType.Acceleration))
        for name, node in reduced.points.items()}
    return FuselageHandles(body, items["nRigidBody"], items["nGenericODE2"], markers, chosen, attach,
                           sensors, cms.nModes)
