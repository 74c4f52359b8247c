"""Scenes: z-invariant obstacles (shapely geometry + material) in water at a source frequency.

Build them in code (:mod:`.builders`), from a TOML scene file or the name of a shipped scene
(:func:`load_scene`), or from a drawing (:func:`obstacles_from_bitmap`), or draw random fields
and corridors (:func:`generate_scene`, seeded). Scenes answer clearance and collision queries
for a sensor disc at batches of poses.
"""

from .bitmap import obstacles_from_bitmap, read_bitmap
from .builders import (
    CASES,
    circle,
    cluttered_corridor,
    ellipse,
    enclosure,
    obstacle_field,
    plates_tunnel,
    polygon,
    rectangle,
    single_plate,
    wall,
)
from .files import load_scene, parse_scene, shipped_scenes
from .generate import generate_scene
from .obstacle import Circle, Ellipse, Obstacle
from .scene import DEFAULT_FREQUENCY, Scene

__all__ = [
    "CASES",
    "DEFAULT_FREQUENCY",
    "Circle",
    "Ellipse",
    "Obstacle",
    "Scene",
    "circle",
    "cluttered_corridor",
    "ellipse",
    "enclosure",
    "generate_scene",
    "load_scene",
    "obstacle_field",
    "obstacles_from_bitmap",
    "parse_scene",
    "plates_tunnel",
    "polygon",
    "read_bitmap",
    "rectangle",
    "shipped_scenes",
    "single_plate",
    "wall",
]
