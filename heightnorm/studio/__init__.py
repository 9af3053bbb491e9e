"""``heightnorm studio``: a local web page with every option of ``heightnorm normal``, a live lit
preview and the matching command line (see docs/studio.md).

:mod:`.options` describes the controls (from the CLI's own parser), :mod:`.api` computes what the
page asks for, :mod:`.server` serves it on 127.0.0.1 with the checks a local server needs.
"""

from .api import Studio, StudioError

__all__ = ["Studio", "StudioError"]
