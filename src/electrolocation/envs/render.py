"""Pictures of a course and a trajectory, for ``render_mode="rgb_array"`` (matplotlib Agg)."""

from __future__ import annotations

import numpy as np

__all__ = ["draw_course"]

_CONDUCTOR, _INSULATOR, _WATER = "#5b6f8a", "#b08552", "#e8f1f8"


def draw_course(course, trajectory: np.ndarray, radius: float, *, width: int = 640,
                height: int = 320) -> np.ndarray:
    """The course's obstacles (or walls), start and finish lines and the trajectory so far.

    Parameters
    ----------
    course : Course or None
        The drawn course (None before the first reset: an empty picture).
    trajectory : numpy.ndarray, shape ``(T, 3)``
        Poses so far, m, m, rad (the last one drawn as the sensor disc).
    radius : float
        Sensor radius, m.
    width, height : int
        Picture size, pixels.

    Returns
    -------
    numpy.ndarray of uint8, shape ``(height, width, 3)``
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Polygon, Rectangle

    figure = Figure(figsize=(width / 100, height / 100), dpi=100)
    canvas = FigureCanvasAgg(figure)
    axes = figure.add_axes((0, 0, 1, 1))
    axes.set_facecolor(_WATER)
    axes.set_axis_off()
    if course is not None:
        length = course.finish_x - course.start_x
        x0, x1 = course.back_x - 0.025 * length, course.finish_x + 0.075 * length
        a = course.half_width
        wall = 0.15 * a
        # equal scales in x and y: the y range follows from the picture's shape (or x from y)
        span = max((x1 - x0) * height / width, 2.2 * (a + wall))
        x1 = x0 + span * width / height
        axes.set_xlim(x0, x1)
        axes.set_ylim(-0.5 * span, 0.5 * span)
        if not course.obstacles:  # a tunnel: its two walls
            conducting = [getattr(course.model, "upper", "conductor") == "conductor",
                          getattr(course.model, "lower", "conductor") == "conductor"]
            for sign, conductor in zip((1, -1), conducting, strict=True):
                axes.add_patch(Rectangle((x0, a if sign > 0 else -a - wall), x1 - x0, wall,
                                         color=_CONDUCTOR if conductor else _INSULATOR))
        for geometry, conductor in course.obstacles:
            for part in getattr(geometry, "geoms", [geometry]):
                axes.add_patch(Polygon(np.asarray(part.exterior.coords), closed=True,
                                       color=_CONDUCTOR if conductor else _INSULATOR))
        for x, style in ((course.start_x, ":"), (course.finish_x, "--")):
            axes.axvline(x, color="#333333", linestyle=style, linewidth=1)
        if len(trajectory):
            axes.plot(trajectory[:, 0], trajectory[:, 1], color="#c0392b", linewidth=1.5)
            axes.add_patch(Circle(tuple(trajectory[-1, :2]), radius, fill=False,
                                  color="#c0392b", linewidth=1.5))
    canvas.draw()
    picture = np.asarray(canvas.buffer_rgba())[..., :3].copy()
    figure.clear()
    return picture
