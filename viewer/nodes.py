"""The 3D scene of the viewer: fuselage, rigid bodies, springs/struts, sensors and labels.

All nodes are server-level (every connected tab gets them). ``update(points)``
moves everything from one stacked (N, 3) point array (see geometry.Stack).
"""
from __future__ import annotations

import dataclasses

import numpy as np

from . import geometry

FUSELAGE_COLOR = (140, 150, 165)   # mid grey-blue: shaded faces read on the white background
LINE_COLOR = (30, 30, 30)
ZONE_COLORS = {"cockpit": (220, 40, 40), "cabin": (240, 150, 0), "fitting": (20, 150, 60),
               "nose": (160, 40, 200), "tail": (30, 110, 220), "engine": (120, 80, 40)}
OTHER_ZONE_COLOR = (90, 90, 90)


@dataclasses.dataclass
class SceneNodes:
    """Handles of the scene nodes and the part index arrays they need."""

    stack: geometry.Stack
    fuselage: object
    fuselage_rms: object
    bodies: list          # [(handle, vertex ids into the body vertices)]
    lines: object
    sensors: object
    labels: list
    label_offset: np.ndarray

    def update(self, points: np.ndarray, labels: bool = True) -> None:
        """Move every node to the stacked points (N, 3) (the sensor labels only if ``labels``);
        call inside ``server.atomic()``."""
        parts = self.stack.split(points)
        self.fuselage.vertices = parts["fuselage"]
        for handle, ids in self.bodies:
            handle.vertices = parts["body"][ids]
        if self.lines is not None:
            self.lines.points = parts["lines"]
        if self.sensors is not None:
            self.sensors.points = parts["sensors"]
            for label, p in zip(self.labels if labels else (), parts["sensors"]):
                label.position = p + self.label_offset

    def show_rms(self, glb_data: bytes | None) -> None:
        """Show the colour-mapped fuselage GLB (None: back to the plain deformable mesh)."""
        if glb_data is not None:
            self.fuselage_rms.glb_data = glb_data
        self.fuselage_rms.visible = glb_data is not None
        self.fuselage.visible = glb_data is None

    def show_labels(self, visible: bool) -> None:
        for label in self.labels:
            label.visible = visible


def _scale_of(stack: geometry.Stack) -> float:
    solid = stack.rest[: stack.parts["body"].stop]
    return float(np.linalg.norm(solid.max(axis=0) - solid.min(axis=0))) if len(solid) else 1.0


def _add_sensors(server, scene, size: float):
    if not len(scene.sensor_names):
        return None, []
    colors = np.array([ZONE_COLORS.get(z, OTHER_ZONE_COLOR) for z in scene.sensor_zones], np.uint8)
    cloud = server.scene.add_point_cloud(
        "/aircraft/sensors", points=scene.sensor_positions.astype(np.float32), colors=colors,
        point_size=size, point_shape="circle", precision="float32", point_shading="flat")
    labels = [server.scene.add_label(f"/aircraft/labels/{i}", f"{name} ({zone})",
                                     position=p + [0, 0, size], font_screen_scale=0.7,
                                     anchor="bottom-center")
              for i, (name, zone, p) in enumerate(zip(scene.sensor_names, scene.sensor_zones,
                                                      scene.sensor_positions))]
    return cloud, labels


def add_scene_nodes(server, scene, stack: geometry.Stack) -> SceneNodes:
    """Create all nodes at the rest geometry and point the initial camera at the aircraft."""
    size = 0.01 * _scale_of(stack)
    server.scene.set_up_direction("+z")
    fuselage = server.scene.add_mesh_simple(
        "/aircraft/fuselage", scene.fuselage_vertices, scene.fuselage_faces,
        color=FUSELAGE_COLOR, side="double")
    grey = np.full((len(scene.fuselage_vertices), 3), 128, np.uint8)
    fuselage_rms = server.scene.add_glb(
        "/aircraft/fuselage_rms",
        geometry.colored_glb(scene.fuselage_vertices, scene.fuselage_faces, grey),
        visible=False, cast_shadow=False, receive_shadow=False)
    bodies = []
    subs = geometry.part_submeshes(scene.body_faces, scene.body_part, len(scene.body_names))
    for name, color, (ids, faces) in zip(scene.body_names, scene.body_colors, subs):
        if len(faces):
            handle = server.scene.add_mesh_simple(
                f"/aircraft/bodies/{name}", scene.body_vertices[ids], faces,
                color=tuple(int(c) for c in color), side="double")
            bodies.append((handle, ids))
    lines = None
    if len(scene.line_points):
        lines = server.scene.add_line_segments(
            "/aircraft/lines", scene.line_points.astype(np.float32), LINE_COLOR,
            thickness=0.4 * size)
    sensors, labels = _add_sensors(server, scene, 1.5 * size)
    position, look_at = geometry.camera_pose(stack.rest)
    server.initial_camera.position = position
    server.initial_camera.look_at = look_at
    server.initial_camera.up = (0.0, 0.0, 1.0)
    return SceneNodes(stack=stack, fuselage=fuselage, fuselage_rms=fuselage_rms, bodies=bodies,
                      lines=lines, sensors=sensors, labels=labels,
                      label_offset=np.array([0.0, 0.0, 1.5 * size]))
