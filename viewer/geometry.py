"""Pure geometry for the viewer: deformed shapes, mode normalisation, RMS maps, colours, camera.

Every moving point set is ``rest (N, 3)`` plus ``C (3N, n)`` (rows x0, y0, z0, x1, ...)
applied to a coordinate vector ``q (n,)``. :class:`Stack` concatenates the
fuselage vertices, body vertices, line endpoints and sensor points of a scene
so that one matrix-vector product per frame deforms everything.
"""
from __future__ import annotations

import dataclasses
import io
import json
import struct

import numpy as np

NAN_COLOR = (150, 150, 150)
PARTS = ("fuselage", "body", "lines", "sensors")


@dataclasses.dataclass(frozen=True)
class Stack:
    """All moving points of a scene.

    rest: (N, 3) float64 [m]; C: (3N, n) float32; parts: name -> slice of points.
    """

    rest: np.ndarray
    C: np.ndarray
    parts: dict

    def split(self, points: np.ndarray) -> dict:
        """(N, 3) -> {"fuselage": (Nv, 3), "body": (Nb, 3), "lines": (Nl, 2, 3), "sensors": (Ns, 3)}."""
        out = {name: points[sl] for name, sl in self.parts.items()}
        out["lines"] = out["lines"].reshape(-1, 2, 3)
        return out


def stack_scene(scene) -> Stack:
    """Concatenate the scene's fuselage, bodies, line endpoints and sensors into one Stack."""
    rests = [scene.fuselage_vertices, scene.body_vertices,
             scene.line_points.reshape(-1, 3), scene.sensor_positions]
    maps = [scene.fuselage_C, scene.body_C, scene.line_C, scene.sensor_C]
    parts, start = {}, 0
    for name, rest in zip(PARTS, rests):
        parts[name] = slice(start, start + len(rest))
        start += len(rest)
    rest = np.concatenate(rests).astype(np.float64)
    C = np.ascontiguousarray(np.concatenate(maps), dtype=np.float32)
    return Stack(rest=rest, C=C, parts=parts)


def displacement(C: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Displacements (N, 3) of the points mapped by C (3N, n) for coordinates q (n,).

    einsum, not ``@``: single-threaded, so a busy machine cannot stall the animation in
    multi-threaded BLAS (measured 1.0 ms vs 3.6 ms for 18k x 150 under load)."""
    return np.einsum("ij,j->i", C, np.asarray(q, dtype=C.dtype)).reshape(-1, 3)


def deformed_vertices(rest: np.ndarray, C: np.ndarray, q: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """rest (N, 3) + scale * C (3N, n) @ q (n,), as (N, 3) float64 [m]."""
    return rest + scale * displacement(C, q)


def mode_display_shape(stack: Stack, phi: np.ndarray) -> np.ndarray:
    """Displacements (N, 3) of all points for eigenvector phi (n,), scaled so that the
    largest fuselage or body point displacement is 1 m (zero shape stays zero)."""
    disp = (stack.C.astype(np.float64) @ np.asarray(phi, dtype=np.float64)).reshape(-1, 3)
    solid = np.concatenate([disp[stack.parts["fuselage"]], disp[stack.parts["body"]]])
    peak = float(np.max(np.linalg.norm(solid, axis=1))) if len(solid) else 0.0
    return disp / peak if peak > 0 else disp


def rms_from_second_moment(C: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """RMS magnitude (N,) of the points mapped by C (3N, n) from Sigma = mean(qdd qdd^T) (n, n).

    sqrt(trace_xyz C_v Sigma C_v^T) = sqrt(sum over xyz of rowwise (C Sigma) * C).
    """
    C64 = np.asarray(C, dtype=np.float64)
    rows = np.einsum("ij,ij->i", C64 @ np.asarray(sigma, dtype=np.float64), C64)
    return np.sqrt(np.clip(rows.reshape(-1, 3).sum(axis=1), 0.0, None))


def db_change(values: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """20 log10(values / reference) [dB]; NaN where the reference is ~0 (zero values: -200 dB)."""
    values = np.asarray(values, dtype=np.float64)
    reference = np.asarray(reference, dtype=np.float64)
    tiny = 1e-12 * max(float(np.nanmax(np.abs(reference), initial=0.0)), 1e-300)
    out = np.full(values.shape, np.nan)
    ok = np.abs(reference) > tiny
    out[ok] = 20.0 * np.log10(np.maximum(np.abs(values[ok]), 1e-10 * np.abs(reference[ok])) / np.abs(reference[ok]))
    return out


def rms_colors(values: np.ndarray, vmin: float, vmax: float, cmap: str = "viridis") -> np.ndarray:
    """Colours (N, 3) uint8 of values on [vmin, vmax] (clipped) with a matplotlib colormap;
    NaN values get NAN_COLOR."""
    import matplotlib

    values = np.asarray(values, dtype=np.float64)
    span = vmax - vmin if vmax > vmin else 1.0
    t = np.clip((values - vmin) / span, 0.0, 1.0)
    rgba = matplotlib.colormaps[cmap](np.nan_to_num(t, nan=0.0))
    colors = np.round(255 * rgba[:, :3]).astype(np.uint8)
    colors[~np.isfinite(values)] = NAN_COLOR
    return colors


def part_submeshes(faces: np.ndarray, face_part: np.ndarray, n_parts: int) -> list:
    """Split one triangle mesh into parts: list of (vertex ids (k,), local faces (m, 3))."""
    out = []
    for part in range(n_parts):
        part_faces = faces[face_part == part]
        ids, local = np.unique(part_faces, return_inverse=True)
        out.append((ids, local.reshape(-1, 3).astype(np.uint32)))
    return out


def camera_pose(points: np.ndarray, direction=(-0.9, -1.1, 0.6), fov_rad: float = np.radians(75)):
    """(position, look_at) of a camera seeing all points (N, 3) from ``direction``
    (default: ahead, left and above the nose, x aft / y right / z up)."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
    d = np.asarray(direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    distance = 0.95 * radius / np.sin(0.5 * fov_rad)
    return center + distance * d, center


def colored_glb(vertices: np.ndarray, faces: np.ndarray, colors: np.ndarray) -> bytes:
    """Binary glTF of a triangle mesh with per-vertex colours (N, 3) uint8 (single-sided)."""
    import trimesh

    rgba = np.concatenate([colors, np.full((len(colors), 1), 255, np.uint8)], axis=1)
    mesh = trimesh.Trimesh(vertices=vertices, faces=faces, vertex_colors=rgba, process=False)
    buf = io.BytesIO()
    mesh.export(buf, file_type="glb")
    return _dielectric(buf.getvalue())


def _dielectric(glb: bytes) -> bytes:
    """Give every primitive of a GLB a non-metallic material (trimesh writes none for vertex
    colours, and glTF's default material is fully metallic: black without an environment map)."""
    (json_len,) = struct.unpack_from("<I", glb, 12)
    doc = json.loads(glb[20:20 + json_len])
    doc["materials"] = [{"pbrMetallicRoughness": {"metallicFactor": 0.0, "roughnessFactor": 0.85},
                         "doubleSided": False}]
    for mesh in doc["meshes"]:
        for primitive in mesh["primitives"]:
            primitive["material"] = 0
    body = json.dumps(doc, separators=(",", ":")).encode()
    body += b" " * (-len(body) % 4)
    rest = glb[20 + json_len:]
    total = 12 + 8 + len(body) + len(rest)
    return struct.pack("<4sII", b"glTF", 2, total) + struct.pack("<I4s", len(body), b"JSON") + body + rest


def auto_scale(stack: Stack, q: np.ndarray, target_m: float = 0.3, samples: int = 200) -> float:
    """Exaggeration factor so that the largest fuselage/body displacement over a
    (subsampled) time history q (T, n) shows as ``target_m`` metres."""
    if len(q) == 0:
        return 1.0
    pick = np.unique(np.linspace(0, len(q) - 1, min(samples, len(q))).astype(int))
    solid = np.r_[np.arange(stack.parts["fuselage"].start, stack.parts["fuselage"].stop),
                  np.arange(stack.parts["body"].start, stack.parts["body"].stop)]
    rows = (3 * solid[:, None] + np.arange(3)).ravel()
    disp = (stack.C[rows] @ q[pick].T.astype(np.float32)).reshape(len(solid), 3, -1)
    peak = float(np.max(np.linalg.norm(disp, axis=1))) if disp.size else 0.0
    return target_m / peak if peak > 0 else 1.0
