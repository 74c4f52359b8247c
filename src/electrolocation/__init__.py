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

#: The Gymnasium environments (``electrolocation.envs``): id, entry point, vector entry point.
_ENVIRONMENTS = (
    ("electrolocation/Tunnel-v0", "tunnel:TunnelEnv", "tunnel:TunnelVectorEnv"),
    ("electrolocation/Corridor-v0", "field:CorridorEnv", "field:CorridorVectorEnv"),
    ("electrolocation/Field-v0", "field:FieldEnv", "field:FieldVectorEnv"),
)


def _register_environments() -> None:
    """Register the environments with Gymnasium, if it is installed, once.

    The entry points are strings: nothing of ``electrolocation.envs`` is imported until an
    environment is made.
    """
    try:
        import gymnasium
    except ImportError:
        return
    for name, entry, vector in _ENVIRONMENTS:
        if name not in gymnasium.registry:
            gymnasium.register(id=name, entry_point=f"electrolocation.envs.{entry}",
                               vector_entry_point=f"electrolocation.envs.{vector}")


_register_environments()
