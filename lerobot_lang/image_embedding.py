"""lerobot 0.6.1's image parquet writing without its no-op embedding pass.

Whenever lerobot writes a data file with image columns outside its episode writer (``aggregate_datasets``
for sharded builds and DAgger's rounds, ``dataset_tools.add_features`` for ``augment asor-clutter``), it
passes the table through ``io_utils.embed_images``: a row-by-row ``datasets.map(embed_table_storage)``
that reads image files named by path into the table. The frames those tools write already hold their
bytes (read from parquet, or encoded from arrays by ``Dataset.from_dict``), so the pass changes nothing
and costs several ms a frame (a 19,000-frame PNG merge: 248 s with it, 12 s without, on this project's
CPU; `benchmarks/merge_time.py`). :func:`skip_no_op_image_embedding` runs it only where some image cell lacks its bytes.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import pyarrow.compute as pc
from datasets import Image
from datasets import arrow_dataset as datasets_arrow_dataset
from datasets import features as datasets_features
from datasets.fingerprint import generate_random_fingerprint
from lerobot.datasets import io_utils as lerobot_io_utils


@contextlib.contextmanager
def skip_no_op_image_embedding() -> Iterator[None]:
    """While it is open, lerobot's ``embed_images`` embeds only tables that need it, and tables get
    random fingerprints (:func:`random_table_fingerprints`)."""
    embed_images = lerobot_io_utils.embed_images

    def embed_images_unless_embedded(dataset):
        return dataset if images_embedded(dataset) else embed_images(dataset)

    lerobot_io_utils.embed_images = embed_images_unless_embedded
    try:
        with random_table_fingerprints():
            yield
    finally:
        lerobot_io_utils.embed_images = embed_images


@contextlib.contextmanager
def random_table_fingerprints() -> Iterator[None]:
    """While it is open, ``datasets`` gives each table made with ``Dataset.from_dict`` a random
    fingerprint instead of hashing all of it with dill (19 % of an LP build's CPU): the fingerprint
    names ``datasets``' cache files, and the in-memory tables lerobot writes and drops have none, so
    they get what ``datasets`` gives any uncached result."""
    fingerprint = datasets_arrow_dataset.generate_fingerprint
    datasets_arrow_dataset.generate_fingerprint = lambda _dataset: generate_random_fingerprint()
    try:
        yield
    finally:
        datasets_arrow_dataset.generate_fingerprint = fingerprint


def images_embedded(dataset) -> bool:
    """True when every image cell of ``dataset`` (a ``datasets.Dataset``) holds its bytes and no other
    column has a type that embedding changes: ``embed_table_storage`` would leave the table as it is."""
    images = [key for key, feature in dataset.features.items() if isinstance(feature, Image)]
    if any(_embeddable(feature) for key, feature in dataset.features.items() if key not in images):
        return False  # another embeddable type (audio, image lists): lerobot's pass as it is
    return not any(pc.any(pc.and_(chunk.is_valid(), chunk.field("bytes").is_null())).as_py()
                   for key in images for chunk in dataset.data.column(key).chunks)


def _embeddable(feature) -> bool:
    """Whether ``embed_table_storage`` changes a column of ``feature``: it holds a type with
    ``embed_storage`` (``datasets``' own ``require_storage_embed`` also says yes for any castable type,
    such as the ``Json`` in lerobot's language columns, which embedding leaves as it is)."""
    if isinstance(feature, dict):
        return any(_embeddable(f) for f in feature.values())
    if isinstance(feature, (datasets_features.List, datasets_features.LargeList)):
        return _embeddable(feature.feature)
    return hasattr(feature, "embed_storage")
