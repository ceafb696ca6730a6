"""Shared look of the report figures (matplotlib, Agg): run colours and line styles, skin projections."""
from __future__ import annotations

import numpy as np

# Okabe-Ito qualitative palette (colour-blind safe), one colour and dash per controller
RUN_COLORS = ("#E69F00", "#56B4E9", "#009E73", "#CC79A7", "#0072B2", "#D55E00", "#999999")
RUN_DASHES = ("-", "--", "-.", (0, (1, 1)), (0, (5, 1, 1, 1)), (0, (3, 1, 1, 1, 1, 1)), (0, (8, 2)))
PASSIVE_STYLE = {"color": "black", "lw": 2.2, "ls": "-", "zorder": 5}

# orthographic views of the fuselage: (title, in-plane axes (horizontal, vertical), viewing direction,
# flip horizontal) - the viewing direction points from the eye into the scene
VIEWS = {
    "top": ("seen from above (top skin)", (0, 1), np.array([0.0, 0.0, -1.0]), False),
    "bottom": ("seen from below (bottom skin)", (0, 1), np.array([0.0, 0.0, 1.0]), False),
    "left": ("seen from the left (port side)", (0, 2), np.array([0.0, 1.0, 0.0]), False),
    "right": ("seen from the right (starboard side)", (0, 2), np.array([0.0, -1.0, 0.0]), False),
}


def run_style(k: int) -> dict:
    """Line style of the k-th controlled run (k from 0)."""
    return {"color": RUN_COLORS[k % len(RUN_COLORS)], "ls": RUN_DASHES[k % len(RUN_DASHES)], "lw": 1.3}


def facing_faces(verts: np.ndarray, faces: np.ndarray, view: str) -> tuple[np.ndarray, np.ndarray]:
    """(indices of the faces turned towards the eye of ``view``, drawing order far to near)."""
    direction = VIEWS[view][2]
    tri = verts[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    visible = np.flatnonzero(normal @ direction < 0)
    depth = tri[visible].mean(axis=1) @ direction            # larger = farther from the eye
    return visible[np.argsort(-depth)], depth


def project(points: np.ndarray, view: str) -> np.ndarray:
    """(..., 2) in-plane coordinates of ``points`` (..., 3) for ``view``: x along the fuselage, then y or z."""
    h, v = VIEWS[view][1]
    return np.stack([points[..., h], points[..., v]], axis=-1)


def pyplot():
    """matplotlib.pyplot on the Agg backend (no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, path, dpi: int = 110, tight: bool = True):
    """Save ``fig`` as PNG, close it, return the path. ``tight``: cropped to its bounding box (one
    more drawing of the figure); False for a figure laid out to fill its canvas."""
    import matplotlib.pyplot as plt
    # zlib level 1: a third of the default's encoding time for a file about 1.3 times larger
    fig.savefig(path, dpi=dpi, bbox_inches="tight" if tight else None, pil_kwargs={"compress_level": 1})
    plt.close(fig)
    return path
