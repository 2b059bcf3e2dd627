"""torchcodec's loader traceback becomes one line, once; other warnings of the logger pass."""

import logging

from lerobot_lang import video_backend


def test_torchcodec_traceback_is_one_line_once_and_other_records_pass(caplog):
    logger = logging.getLogger(video_backend.LOGGER)
    video_backend.install()
    video_backend.install()  # idempotent: one filter
    assert sum(isinstance(f, video_backend._TorchcodecTraceback) for f in logger.filters) == 1
    for f in logger.filters:
        if isinstance(f, video_backend._TorchcodecTraceback):
            f.noticed = False
    traceback = "Could not load libtorchcodec.\n" + "Traceback ...\n" * 50
    with caplog.at_level(logging.WARNING, logger=video_backend.LOGGER):
        for _ in range(3):
            logger.warning(f"{traceback}\n'torchcodec' is installed but cannot be loaded (see the error above). "
                           "Falling back to 'pyav' as a default decoder.")
        logger.warning("some other warning")
    messages = [r.getMessage() for r in caplog.records]
    assert messages == [video_backend.SHORT, "some other warning"]
