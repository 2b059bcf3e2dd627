"""One line instead of torchcodec's traceback when it cannot load (no system FFmpeg libraries).

lerobot 0.6.1 probes torchcodec whenever it builds a ``DatasetConfig`` or opens a dataset without
an explicit ``video_backend`` (``lerobot.utils.import_utils.get_safe_default_video_backend``): even
``lerobot-train --dataset.video_backend=pyav`` builds the default first. Where the probe fails it
logs the whole loader traceback (~100 lines) every time, then falls back to pyav, which is what
our configs select anyway. :func:`install` (run when lerobot imports our plugin, and by our CLI)
replaces that warning by one line, once per process; every other warning passes unchanged.
"""

from __future__ import annotations

import logging

LOGGER = "lerobot.utils.import_utils"
SHORT = ("torchcodec cannot load here (no system FFmpeg libraries): videos decode with pyav. "
         "Install FFmpeg 4-8 shared libraries to use torchcodec.")


class _TorchcodecTraceback(logging.Filter):
    """Drops lerobot's "torchcodec is installed but cannot be loaded" records after a one-line notice."""

    def __init__(self):
        super().__init__()
        self.noticed = False

    def filter(self, record: logging.LogRecord) -> bool:
        if "'torchcodec' is installed but cannot be loaded" not in record.getMessage():
            return True
        if self.noticed:
            return False
        self.noticed = True
        record.msg, record.args = SHORT, ()
        return True


def install() -> None:
    logger = logging.getLogger(LOGGER)
    if not any(isinstance(f, _TorchcodecTraceback) for f in logger.filters):
        logger.addFilter(_TorchcodecTraceback())
