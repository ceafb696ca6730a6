"""The fuselage zones' mass and stiffness on the NOMINAL Craig-Bampton basis (cached), for perturbed aircraft.

The FE matrices are linear in each zone's density and Young's modulus (one material per zone,
Poisson's ratio shared): M = Σ_z M_z, K = Σ_z K_z. Projected on the floating body's basis
T = [rigid fields about the frame origin, Ψ_CB] (the FFRF body's coordinates: frame translation,
frame rotation, modal), each zone gives M̄_z = Tᵀ M_z T and K̄_z = Tᵀ K_z T, small matrices of the
reduced size. A perturbed aircraft with zone masses m_z + Δm_z (non-structural mass smeared over
the zone, as the model does) and moduli f_z E_z has, on the same basis,

    M̄ = M̄_0 + Σ_z (Δm_z / m_z) M̄_z,    K̄ = K̄_0 + Σ_z (f_z - 1) K̄_z,

with no new mesh and no new reduction. What that leaves out is the change of the basis itself,
measured by :func:`projection_check` against a fresh reduction of the perturbed aircraft.

The zone matrices need the zone-by-zone assembly once per reduction: the mesh is regenerated
(netgen is deterministic for the same parameters; the node positions are checked against the
cached reduction) and imported once per zone with the other zones' density and modulus at zero.
"""
from __future__ import annotations

import numpy as np

from . import cache
from . import fuselage as fz

SOURCES = "davi.model.perturb_zones"
F_MAX_HZ = 40.0        # the projection check compares the free-free modes below this


def basis(red) -> np.ndarray:
    """(3 N, 6 + m) T: rigid fields about the origin (the FFRF frame), then the Craig-Bampton modes."""
    from .craig_bampton import rigid_fields
    return np.hstack([rigid_fields(red.node_positions, np.zeros(3)), red.modes])


def _project(t: np.ndarray, m) -> np.ndarray:
    r = t.T @ (m @ t)
    return 0.5 * (r + r.T)


def _zone_arrays(red, log) -> dict:
    import ngsolve
    from exudyn.FEM import FEMinterface
    from .craig_bampton import quiet
    p = red.params
    log("robustness: zone matrices on the nominal reduced basis (mesh regenerated once) ...")
    with quiet():
        mesh, volumes = fz.mesh_fuselage(p)
    t = basis(red)
    nominal = fz.zone_materials(p, volumes)
    out = {"M0": _project(t, red.fem.GetMassMatrix()), "K0": _project(t, red.fem.GetStiffnessMatrix())}
    for zone in fz.ZONES:
        materials = {z: {**v, "density": v["density"] if z == zone else 0.0,
                         "youngsModulus": v["youngsModulus"] if z == zone else 0.0} for z, v in nominal.items()}
        fem = FEMinterface()
        with quiet():      # the import raises the mesh's order in place: each zone imports a copy
            fem.ImportMeshFromNGsolve(ngsolve.Mesh(mesh.ngmesh.Copy()), materials=materials, boundaryNamesList=list(fz.PADS),
                                      meshOrder=p.mesh_order)
        pos = fem.GetNodePositionsAsArray()
        if pos.shape != red.node_positions.shape or not np.allclose(pos, red.node_positions, atol=1e-9):
            raise RuntimeError("the regenerated fuselage mesh differs from the cached reduction's; "
                               "clear the cache entry of this preset and rebuild")
        out[f"M_{zone}"] = _project(t, fem.GetMassMatrix())
        out[f"K_{zone}"] = _project(t, fem.GetStiffnessMatrix())
    out["zone_mass"] = np.array([p.zone(z).mass for z in fz.ZONES])
    return out


def zone_matrices(red, log=print) -> dict:
    """{"M0", "K0": nominal reduced (6 + m) matrices, "M_<zone>", "K_<zone>", "zone_mass"} (cached)."""
    return cache.get_or_compute("zone-matrices", {"reduction": red.cache_key}, cache.source_files(SOURCES),
                                lambda: _zone_arrays(red, log), log=log)


def projected(zm: dict, zone_changes: dict) -> tuple[np.ndarray, np.ndarray]:
    """(M̄, K̄) on the nominal basis for ``zone_changes`` {zone: (Δm [kg], stiffness factor)}."""
    m, k = zm["M0"].copy(), zm["K0"].copy()
    for zone, (dm, factor) in zone_changes.items():
        mass = float(zm["zone_mass"][fz.ZONES.index(zone)])
        m += (dm / mass) * zm[f"M_{zone}"]
        k += (factor - 1.0) * zm[f"K_{zone}"]
    return m, k


def perturbed_params(p: fz.FuselageParams, zone_changes: dict) -> fz.FuselageParams:
    """The fuselage parameters of the perturbed aircraft (for a fresh reduction)."""
    changes = {}
    for zone, (dm, factor) in zone_changes.items():
        z = p.zone(zone)
        changes[f"{zone}__mass_nonstructural"] = z.mass_nonstructural + dm
        changes[f"{zone}__youngs_modulus"] = z.youngs_modulus * factor
    return fz.with_changes(p, **changes)


def free_free_hz(m: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Elastic free-free frequencies [Hz] of reduced (M, K) (the six rigid-body modes dropped)."""
    from scipy.linalg import eigh
    w2 = eigh(0.5 * (k + k.T), 0.5 * (m + m.T), eigvals_only=True)
    return np.sqrt(np.abs(w2[6:])) / (2 * np.pi)


def projection_check(red, zm: dict, zone_changes: dict, log=print) -> dict:
    """Free-free modes below ``F_MAX_HZ`` of the perturbed fuselage: projected on the nominal basis vs a
    fresh Craig-Bampton reduction of the perturbed parameters (cached like any reduction)."""
    from .craig_bampton import reduce_fuselage
    fresh = reduce_fuselage(perturbed_params(red.params, zone_changes), log=log)
    proj = free_free_hz(*projected(zm, zone_changes))
    t = basis(fresh)
    ref = free_free_hz(_project(t, fresh.fem.GetMassMatrix()), _project(t, fresh.fem.GetStiffnessMatrix()))
    nominal = free_free_hz(zm["M0"], zm["K0"])
    n = int(np.sum(ref < F_MAX_HZ))
    rel = np.abs(proj[:n] - ref[:n]) / ref[:n]
    moved = np.abs(nominal[:n] - ref[:n]) / ref[:n]
    return {"fresh_hz": ref[:n].tolist(), "projected_hz": proj[:n].tolist(), "nominal_hz": nominal[:n].tolist(),
            "max_rel_error": float(rel.max(initial=0.0)), "max_rel_shift": float(moved.max(initial=0.0))}
