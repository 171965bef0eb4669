"""jumpopt: optimal explosive motions of legged robots with elastic bi-articular actuation."""

from .config import Config, ConfigError, load_config
from .model import Robot

__all__ = ["Config", "ConfigError", "Robot", "load_config"]
__version__ = "0.1.0"
