"""Fuselage finite-element mesh: parameters, netgen/OCC geometry, zones and named points.

Aircraft frame (fixed, the suspension is built on it): x aft (nose tip at x = 0), y to the
right (pilot side), z up, cabin floor underside at z = 0; SI units.

The thin-walled airframe (skin, stringers, frames) is modelled as *equivalent solid walls*
a few centimetres thick, so that a mesh of 0.2-0.5 m quadratic tets stays small. Each zone
(cockpit, cabin, upper deck, frame 6, tail boom, tail/fin, fitting pads) has its own
equivalent Young's modulus, tuned to the modal targets, and its own mass: structural plus
non-structural (crew, fuel, equipment, payload) smeared uniformly over the zone volume, so
the density of a zone is ``(mass_structure + mass_nonstructural) / volume``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .params_base import apply_layers, from_table, integer, preset_files, quantity, read_toml
from .paths import data_dir

from .layout import (BOOM_AXIS_Z, BOOM_RADIUS, BOOM_X, BOOM_ZONE_X, CABIN_HALF_WIDTH, CABIN_X, DECK_X, FIN,  # noqa: F401
                     NOSE_END, PAD_HEIGHT, PADS, ROOF_Z, TAIL_X, X_GEARBOX, ZONES, point_targets)

# nose side profile (x, z) and plan view (x, y), outer surface
NOSE_SIDE = [(0.35, 0.0), (NOSE_END, 0.0), (NOSE_END, ROOF_Z), (1.5, ROOF_Z), (0.3, 1.0),
             (0.0, 0.7), (0.0, 0.35)]
NOSE_PLAN = [(0.0, -0.6), (1.2, -CABIN_HALF_WIDTH), (NOSE_END, -CABIN_HALF_WIDTH),
             (NOSE_END, CABIN_HALF_WIDTH), (1.2, CABIN_HALF_WIDTH), (0.0, 0.6)]


@dataclass(frozen=True)
class ZoneParams:
    """Equivalent material and mass of one structural zone."""
    youngs_modulus: float = quantity("Pa", 1e6, 3e11, doc="equivalent Young's modulus of the solid wall, [1e6, 3e11] Pa")
    mass_structure: float = quantity("kg", 0.0, 1e4, doc="airframe mass of the zone, [0, 1e4] kg")
    mass_nonstructural: float = quantity("kg", 0.0, 1e4, doc="crew/fuel/equipment/payload smeared over the zone, [0, 1e4] kg")

    @property
    def mass(self) -> float:
        return self.mass_structure + self.mass_nonstructural


@dataclass(frozen=True)
class FuselageParams:
    """Fuselage FE model and its Craig-Bampton reduction (table ``[fuselage]``)."""
    mesh_size: float = quantity("m", 0.1, 0.5, doc="netgen maxh, [0.1, 0.5] m (above 0.5 the 0.4 m boom and the 2 m cabin get < 5 elements across)")
    mesh_grading: float = quantity("-", 0.1, 1.0, doc="netgen grading (growth of the element size away from small features), [0.1, 1]")
    mesh_order: int = integer(1, 2, doc="tet order: 2 (quadratic, default; order 1 locks in thin walls) or 1")
    n_eigen_modes: int = integer(0, 300, doc="fixed-interface eigenmodes in the Craig-Bampton basis, [0, 300]")
    interface_modes: int = integer(0, 6 * (len(PADS) - 1), doc=f"characteristic constraint modes kept of the {6 * (len(PADS) - 1)} static (interface) modes, [0, {6 * (len(PADS) - 1)}]; 0 keeps all (no interface reduction)")
    damping_ratio: float = quantity("-", 0.0, 1.0, hi_open=True, doc="modal damping ratio of the fuselage modes, [0, 1)")
    poissons_ratio: float = quantity("-", 0.0, 0.45, doc="Poisson's ratio of all zones, [0, 0.45]")
    skin_thickness: float = quantity("m", 0.01, 0.2, doc="equivalent wall of cockpit, cabin sides/roof and fin, [0.01, 0.2] m")
    floor_thickness: float = quantity("m", 0.01, 0.4, doc="equivalent cabin/cockpit floor (floor beams + belly), [0.01, 0.4] m")
    deck_thickness: float = quantity("m", 0.01, 0.4, doc="equivalent upper deck (roof x in [3.0, 6.5]), [0.01, 0.4] m")
    boom_wall_thickness: float = quantity("m", 0.01, 0.2, doc="equivalent tail-boom wall, [0.01, 0.2] m")
    frame_width: float = quantity("m", 0.02, 0.5, doc="axial width of frame 6 (ring at x = 4.4), [0.02, 0.5] m")
    frame_depth: float = quantity("m", 0.02, 0.6, doc="radial depth of frame 6 inside the skin, [0.02, 0.6] m")
    cockpit_joint_length: float = quantity("m", 0.05, 0.5, doc="length of the cockpit joint zone x in [2.0 - L, 2.0], [0.05, 0.5] m")
    cockpit: ZoneParams  # x < 2.0 - cockpit_joint_length
    cockpit_joint: ZoneParams  # x in [2.0 - cockpit_joint_length, 2.0]: its E sets the nose bending mode
    cabin: ZoneParams    # 2.0 <= x <= 6.8 outside deck and frame 6
    deck: ZoneParams     # thick roof x in [3.0, 6.5]
    frame6: ZoneParams   # ring at x = 4.4 inside the skin
    boom: ZoneParams     # x in [6.8, 12.4]: aft cabin with the boom junction, tail boom
    tail: ZoneParams     # x > 12.4: boom end, fin, tail rotor and gearboxes
    pads: ZoneParams     # the six fitting/engine pads together (steel)

    def check(self) -> str | None:
        if 2 * self.boom_wall_thickness >= BOOM_RADIUS:
            return f"boom_wall_thickness = {self.boom_wall_thickness} must be < {BOOM_RADIUS / 2} m (half the boom radius)"
        free = ROOF_Z - self.floor_thickness - self.deck_thickness - 2 * self.frame_depth
        if free < 0.5:
            return ("floor_thickness + deck_thickness + 2 frame_depth must leave >= 0.5 m of cabin "
                    f"height (left {free:.3f} m of {ROOF_Z} m)")
        if self.skin_thickness + self.frame_depth > 0.6 * CABIN_HALF_WIDTH:
            return "skin_thickness + frame_depth must be < 0.78 m (frame 6 would close the cabin)"
        return None

    def zone(self, name: str) -> ZoneParams:
        return getattr(self, name)

    @property
    def mass(self) -> float:
        return sum(self.zone(z).mass for z in ZONES)


def load_fuselage_params(path: str | Path | None = None, preset: str = "default") -> FuselageParams:
    """Read ``[fuselage]`` from ``path`` (default data/fuselage.toml), merged with
    ``data/presets/<preset>.toml`` when ``preset != "default"``; errors name file and key."""
    path = Path(path) if path is not None else data_dir() / "fuselage.toml"
    layers = preset_files(preset, data_dir())
    table, _ = apply_layers({"fuselage": read_toml(path).get("fuselage", {})}, {}, layers, only="fuselage")
    return from_table(FuselageParams, table["fuselage"], " + ".join(map(str, [path, *layers])), "fuselage.")


def with_changes(p: FuselageParams, **changes) -> FuselageParams:
    """``dataclasses.replace`` that also accepts ``zone__field=value`` (e.g. ``boom__youngs_modulus``)."""
    zones: dict[str, dict] = {}
    for key in [k for k in changes if "__" in k]:
        zone, field = key.split("__", 1)
        zones.setdefault(zone, {})[field] = changes.pop(key)
    for zone, fields in zones.items():
        changes[zone] = dataclasses.replace(p.zone(zone), **fields)
    return dataclasses.replace(p, **changes)


# --- geometry ------------------------------------------------------------------------------
def _polygon_prism(pts, plane: str, a0: float, a1: float):
    """Prism of polygon ``pts`` (in the 'xz' or 'xy' plane) between a0 and a1 along the normal."""
    from netgen.occ import Face, Pnt, Segment, Vec, Wire, Prism
    if plane == "xz":
        q = [Pnt(u, a0, v) for u, v in pts]
        vec = Vec(0, a1 - a0, 0)
    else:
        q = [Pnt(u, v, a0) for u, v in pts]
        vec = Vec(0, 0, a1 - a0)
    wire = Wire([Segment(q[i], q[(i + 1) % len(q)]) for i in range(len(q))])
    return Prism(Face(wire), vec)


def _ccw(pts):
    p = np.asarray(pts, float)
    area = 0.5 * np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1])
    return list(pts) if area > 0 else list(pts)[::-1]


def offset_polygon(pts, t: float) -> list[tuple[float, float]]:
    """Inward offset by ``t`` of a convex polygon (any orientation), counter-clockwise result."""
    p = np.asarray(_ccw(pts), float)
    n = len(p)
    lines = []
    for i in range(n):
        d = (p[(i + 1) % n] - p[i]) / np.linalg.norm(p[(i + 1) % n] - p[i])
        lines.append((p[i] + t * np.array([-d[1], d[0]]), d))  # left normal points inward
    out = []
    for i in range(n):
        (p1, d1), (p2, d2) = lines[i - 1], lines[i]
        s = np.linalg.solve(np.array([d1, -d2]).T, p2 - p1)
        out.append((float(p1[0] + s[0] * d1[0]), float(p1[1] + s[0] * d1[1])))
    return out


def _nose(p: FuselageParams):
    """Outer and inner (cavity) solids of the cockpit; the cavity opens into the cabin."""
    from netgen.occ import Box, Pnt

    def open_aft(poly):  # move the aft edge of the cavity into the cabin so they connect
        return [(x + 0.5 if x > NOSE_END - 0.3 else x, v) for x, v in poly]
    t = p.skin_thickness
    outer = _polygon_prism(_ccw(NOSE_SIDE), "xz", -2, 2) * _polygon_prism(_ccw(NOSE_PLAN), "xy", -1, 3)
    inner = (_polygon_prism(open_aft(offset_polygon(NOSE_SIDE, t)), "xz", -2, 2)
             * _polygon_prism(open_aft(offset_polygon(NOSE_PLAN, t)), "xy", -1, 3)
             * Box(Pnt(-1, -2, p.floor_thickness), Pnt(3, 2, 3)))
    return outer, inner


def _zone_boxes(p: FuselageParams) -> dict:
    from netgen.occ import Box, Pnt
    t, fw, big = p.skin_thickness, p.frame_width, 5.0
    z_deck = ROOF_Z - p.deck_thickness
    return {
        "cockpit": Box(Pnt(-big, -big, -big), Pnt(NOSE_END - p.cockpit_joint_length, big, big)),
        "cockpit_joint": Box(Pnt(NOSE_END - p.cockpit_joint_length, -big, -big), Pnt(NOSE_END, big, big)),
        "deck": Box(Pnt(DECK_X[0], -big, z_deck), Pnt(DECK_X[1], big, ROOF_Z)),
        "frame6": Box(Pnt(X_GEARBOX - fw / 2, -CABIN_HALF_WIDTH + t, p.floor_thickness),
                      Pnt(X_GEARBOX + fw / 2, CABIN_HALF_WIDTH - t, z_deck)),
        "boom": Box(Pnt(BOOM_ZONE_X, -big, -big), Pnt(TAIL_X, big, big)),
        "tail": Box(Pnt(TAIL_X, -big, -big), Pnt(3 * big, big, big)),
    }


def _shell(p: FuselageParams):
    """The hollow airframe (one solid): cockpit + cabin + boom + fin minus the cavities."""
    from netgen.occ import Box, Cylinder, Pnt, X
    t, hw, fw, fd = p.skin_thickness, CABIN_HALF_WIDTH, p.frame_width, p.frame_depth
    z_deck = ROOF_Z - p.deck_thickness
    nose_out, nose_in = _nose(p)
    cabin_out = Box(Pnt(CABIN_X[0], -hw, 0.0), Pnt(CABIN_X[1], hw, ROOF_Z))
    cabin_in = Box(Pnt(CABIN_X[0] - 0.1, -hw + t, p.floor_thickness), Pnt(CABIN_X[1] - t, hw - t, ROOF_Z - t))
    deck = Box(Pnt(DECK_X[0], -2 * hw, z_deck), Pnt(DECK_X[1], 2 * hw, 2 * ROOF_Z))
    ring = (Box(Pnt(X_GEARBOX - fw / 2, -2 * hw, -1.0), Pnt(X_GEARBOX + fw / 2, 2 * hw, 2 * ROOF_Z))
            - Box(Pnt(X_GEARBOX - fw, -hw + t + fd, p.floor_thickness + fd), Pnt(X_GEARBOX + fw, hw - t - fd, z_deck - fd)))
    boom_out = Cylinder(Pnt(CABIN_X[1] - 0.2, 0, BOOM_AXIS_Z), X, r=BOOM_RADIUS, h=BOOM_X[1] - CABIN_X[1] + 0.2)
    tb = p.boom_wall_thickness
    boom_in = Cylinder(Pnt(CABIN_X[1], 0, BOOM_AXIS_Z), X, r=BOOM_RADIUS - tb, h=BOOM_X[1] - tb - CABIN_X[1])
    (fx0, fx1), fy, (fz0, fz1) = FIN
    fin = Box(Pnt(fx0, -fy, fz0), Pnt(fx1, fy, fz1))
    outer = nose_out + cabin_out + boom_out + fin
    inner = nose_in + (cabin_in - deck - ring) + boom_in
    return outer - inner


def _pads():
    from netgen.occ import Box, Pnt, Z
    pads = []
    for name, (x, y, a) in PADS.items():
        box = Box(Pnt(x - a / 2, y - a / 2, ROOF_Z), Pnt(x + a / 2, y + a / 2, ROOF_Z + PAD_HEIGHT))
        box.faces.Max(Z).name = name
        pads.append(box)
    return pads


def build_geometry(p: FuselageParams):
    """OCC shape with one material per zone and named pad top faces; returns (shape, volumes [m^3])."""
    from netgen.occ import Glue
    shell = _shell(p)
    pieces, volumes, rest = [], {}, shell
    for name, box in _zone_boxes(p).items():
        piece = shell * box
        piece.mat(name)
        pieces.append(piece)
        volumes[name] = piece.mass
        rest = rest - box
    rest.mat("cabin")
    volumes["cabin"] = rest.mass
    pads = _pads()
    for pad in pads:
        pad.mat("pads")
    volumes["pads"] = sum(pad.mass for pad in pads)
    return Glue(pieces + [rest] + pads), volumes


def zone_materials(p: FuselageParams, volumes: dict) -> dict:
    """Exudyn ``materials`` dict: equivalent E, Poisson's ratio and density = zone mass / volume."""
    return {z: {"youngsModulus": p.zone(z).youngs_modulus, "poissonsRatio": p.poissons_ratio,
                "density": p.zone(z).mass / volumes[z]} for z in ZONES}


def mesh_fuselage(p: FuselageParams, n_threads: int = 2):
    """Netgen volume mesh (first order; Exudyn raises it to ``mesh_order``) and zone volumes."""
    import ngsolve
    from netgen.meshing import SetMessageImportance
    from netgen.occ import OCCGeometry
    SetMessageImportance(0)
    ngsolve.SetNumThreads(n_threads)
    shape, volumes = build_geometry(p)
    mesh = ngsolve.Mesh(OCCGeometry(shape).GenerateMesh(maxh=p.mesh_size, grading=p.mesh_grading))
    return mesh, volumes


def node_zone_mask(mesh) -> np.ndarray:
    """(n_points, len(ZONES)) bool: node belongs to an element of that zone (call after SecondOrder)."""
    names = mesh.GetMaterials()
    col = np.array([ZONES.index(n) for n in names])
    n_points = len(mesh.ngmesh.Points())
    mask = np.zeros((n_points, len(ZONES)), bool)
    for el in mesh.ngmesh.Elements3D():
        mask[[pt.nr - 1 for pt in el.points], col[el.index - 1]] = True
    return mask


# --- named points (sensor locations): targets in model/layout.py ---------------------------
def snap_points(positions: np.ndarray, zone_mask: np.ndarray, surface_nodes: np.ndarray,
                targets: dict) -> tuple[dict[str, int], dict[str, float]]:
    """Nearest surface node of the allowed zones for each target: (name -> index, name -> distance [m])."""
    index, dist = {}, {}
    on_surface = np.zeros(len(positions), bool)
    on_surface[surface_nodes] = True
    for name, (xyz, zones) in targets.items():
        ok = on_surface & zone_mask[:, [ZONES.index(z) for z in zones]].any(axis=1)
        cand = np.flatnonzero(ok)
        d = np.linalg.norm(positions[cand] - np.asarray(xyz), axis=1)
        index[name] = int(cand[np.argmin(d)])
        dist[name] = float(d.min())
    return index, dist


def pad_points(positions: np.ndarray, interfaces: dict[str, np.ndarray]):
    """Node nearest the centre of each pad's top face: (name -> index, name -> distance [m])."""
    index, dist = {}, {}
    for name, nodes in interfaces.items():
        x, y, _ = PADS[name]
        d = np.linalg.norm(positions[nodes] - np.array([x, y, ROOF_Z + PAD_HEIGHT]), axis=1)
        index[name] = int(nodes[np.argmin(d)])
        dist[name] = float(d.min())
    return index, dist
