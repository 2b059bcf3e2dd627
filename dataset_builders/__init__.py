"""Dataset builders: one module per source format, all writing through :mod:`dataset_builders.writer`."""
