"""electrolocation — electric-sense navigation for underwater robots.

Electric images of a ring electro-sensor (analytic and numerical), wide-field integration,
static feedback control and closed-loop navigation, after the 2013 dissertation
"Electrolocation-Based Obstacle Avoidance and Autonomous Navigation in Underwater Environments".
"""

from .errors import ElectrolocationError
from .geometry import Pose
from .materials import Material, get_material
from .sensor import RingSensor

__version__ = "0.1.0"

__all__ = ["ElectrolocationError", "Material", "Pose", "RingSensor", "__version__", "get_material"]
