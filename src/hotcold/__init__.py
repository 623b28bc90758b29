"""hotcold: keep a robot close to a person carrying a radio-emitting sensor, from RSSI alone.

Implements the Hot-Cold scheme (controller, radio and mobility models, batch simulator,
rotation-angle analyses) of Lagkas et al., "Signal Strength based Scheme for Following
Mobile IoT Devices in Dynamic Environments".
"""

from hotcold import _jit_cache
from hotcold.errors import ConfigError, HotColdError, ReadingError

_jit_cache.configure()

__version__ = "0.2.0"

__all__ = ["ConfigError", "HotColdError", "ReadingError", "__version__"]
