"""Data augmentation converters for LeRobot datasets (``lerobot-lang augment``): ASOR synthetic clutter."""
