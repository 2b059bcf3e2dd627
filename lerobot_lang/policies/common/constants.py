"""Feature keys and the detection-row layout shared by the env, the datasets' readers and the policies.

Dependency-free (no torch, no lerobot): the env config and the viewers import it cheaply.
"""

OBS_OBJECTS = "observation.objects"
"""The lang_tabletop env's and the datasets' detection rows, ``(n_detections, OBJECT_ROW_DIM)`` floats."""

TOP_CAMERA = "observation.images.top"
"""The env's top camera, the one the sim's oracle detector renders the detection rows from."""

OBJECT_ROW_FIELDS = ("class_id", "ymin", "xmin", "ymax", "xmax")
"""One detection row (LanguagePolicies' layout): the catalog class id, then the box in [0, 1] image units."""

OBJECT_ROW_DIM = len(OBJECT_ROW_FIELDS)
"""5 numbers per detection row."""

N_CLASS_IDS = 24
"""Detection class ids 0..23: 0 = empty row / other object, 1..20 bowls, 21..23 cups."""
