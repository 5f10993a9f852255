"""The TAK bridge (docs/tak.md): MARS missions on ATAK/WinTAK/iTAK maps over Cursor on Target, and TAK users'
positions and markers back in. ``attach(service, options)`` is the hook ``mars serve --tak`` enters."""

from api.tak.bridge import TakBridge, TakOptions, attach
from api.tak.link import TakEndpoint, TakUrlError
from api.tak.publish import PublishOptions

__all__ = ["PublishOptions", "TakBridge", "TakEndpoint", "TakOptions", "TakUrlError", "attach"]
