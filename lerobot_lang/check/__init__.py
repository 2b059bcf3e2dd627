"""``lerobot-lang check``: is a LeRobot v3.0 dataset on disk complete and consistent?

:func:`check_dataset` runs the checks and returns a :class:`CheckReport` (``.ok`` is False as soon
as one finding is an error). The check families (:data:`CHECKS`), one module each, each named in its
findings; ``check_dataset(..., checks=[...])`` runs a subset (``metadata`` always runs first):

* ``metadata`` (:mod:`.metadata`): ``meta/info.json``, ``stats.json``, ``tasks.parquet``, ``episodes/``, totals;
* ``schema`` (:mod:`.schema`): each data parquet's columns, dtypes and shapes against ``info.json``;
* ``episodes`` (:mod:`.episodes`): ``meta/episodes`` rows against the data rows, ``frame_index``, ``timestamp``;
* ``values`` (:mod:`.values`): no NaN/inf; values within the ``meta/stats.json`` min/max;
* ``language`` (:mod:`.language`): lerobot's annotation validators on the language columns;
* ``videos`` (:mod:`.videos`): first, middle and last frame of each episode and camera decode;
* ``task_spec`` (:mod:`.task_spec`): our sidecar's sentences parse to the recorded task spec.

Every builder (``dataset_builders.writer``'s last step, and ``augment``) runs the check on the staged
dataset and publishes nothing if it fails (:func:`check_before_publish`, :class:`DatasetCheckFailed`,
exit code 1). Every call into lerobot's internals is in :mod:`.lerobot_compat`.

Fast on big datasets: everything but the video decoding is vectorised pyarrow/numpy over whole
parquet files. Importing this package is cheap (numpy, pyarrow and lerobot load when a check runs).
"""

from lerobot_lang.check.report import (
    CHECKS,
    ERROR,
    NOTE,
    WARNING,
    CheckInputError,
    CheckReport,
    DatasetCheckFailed,
    Finding,
)
from lerobot_lang.check.runner import check_before_publish, check_dataset, select_checks

__all__ = [
    "CHECKS",
    "ERROR",
    "NOTE",
    "WARNING",
    "CheckInputError",
    "CheckReport",
    "DatasetCheckFailed",
    "Finding",
    "check_before_publish",
    "check_dataset",
    "select_checks",
]
