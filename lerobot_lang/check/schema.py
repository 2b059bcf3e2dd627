"""``schema``: each data parquet has exactly the non-video features of ``info.json``, with the declared
dtype and shape (shapes are read from the list lengths, so a (6, 5) feature stored with 4 rows is
caught); the language and image columns cast to lerobot's feature types.
"""

from __future__ import annotations

import numpy as np

from lerobot_lang.check import lerobot_compat
from lerobot_lang.check.data import DataFile, Dataset, is_list, storage
from lerobot_lang.check.report import ERROR, Collector


def check(ds: Dataset, out: Collector) -> None:
    expected = {k: spec for k, spec in ds.info.features.items() if spec["dtype"] != "video"}
    for data in ds.files:
        columns = set(data.table.column_names)
        for key in sorted(set(expected) - columns):
            out.add("schema", ERROR, data.relpath, key, "feature of meta/info.json missing from the parquet")
        for key in sorted(columns - set(expected)):
            out.add("schema", ERROR, data.relpath, key, "column not declared in meta/info.json features")
        for key in sorted(set(expected) & columns):
            spec = expected[key]
            if spec["dtype"] in ("language", "image"):
                _check_cast(data, key, spec, out)
            else:
                _check_numeric_column(data, key, spec, out)


def _check_numeric_column(data: DataFile, key: str, spec: dict, out: Collector) -> None:
    """Leaf dtype and (from the list lengths) shape of one feature column."""
    import pyarrow.compute as pc

    array = storage(data.table.column(key).combine_chunks())
    shape = [int(n) for n in spec["shape"]]
    if shape == [1] and not is_list(array.type):
        shape = []  # scalars (timestamp, index, ...) are stored flat
    stored_shape = []
    for level, size in enumerate(shape):
        if not is_list(array.type):
            break
        lengths = pc.list_value_length(array).to_numpy(zero_copy_only=False)
        if array.null_count or (lengths != size).any():
            bad = np.flatnonzero(lengths != size) if not array.null_count else np.flatnonzero(array.is_null())
            row = int(bad[0])
            out.add("schema", ERROR, data.relpath, key,
                    f"rows of shape {shape} expected: row {row} has {lengths[row]} values at level {level} "
                    f"({len(bad)} bad rows)", episode=int(data.episode_index[row]))
            return
        stored_shape.append(size)
        array = array.flatten()
    if is_list(array.type) or len(stored_shape) != len(shape):
        out.add("schema", ERROR, data.relpath, key, f"stored as {data.table.schema.field(key).type}, "
                f"meta/info.json says shape {list(spec['shape'])}")
        return
    try:
        stored = np.dtype(array.type.to_pandas_dtype()).name
    except NotImplementedError:
        stored = str(array.type)
    if stored != spec["dtype"] and not (spec["dtype"] == "string" and stored == "object"):
        out.add("schema", ERROR, data.relpath, key,
                f"dtype is {array.type} in the parquet, meta/info.json says {spec['dtype']}")


def _check_cast(data: DataFile, key: str, spec: dict, out: Collector) -> None:
    """Language and image columns must cast to lerobot's feature, as ``datasets`` casts them on loading.

    (lerobot's own language writer leaves null, float64 and struct children that only this cast
    normalises; images are ``{bytes, path}`` structs.)
    """
    schema = lerobot_compat.feature_arrow_schema(key, spec)
    try:
        lerobot_compat.cast_table(data.table.select([key]), schema)
    except (ValueError, TypeError, NotImplementedError) as error:
        out.add("schema", ERROR, data.relpath, key, f"{data.table.schema.field(key).type} does not cast to "
                f"lerobot's {spec['dtype']} feature: {str(error).splitlines()[0]}")
