"""Feature keys and the detection-row layout shared by the env, the datasets' readers and the policies.

Dependency-free (no torch, no lerobot): the env config, the builders and the viewers import it cheaply.

**The detections feature** ``observation.objects`` holds LanguagePolicies' detection rows
``[class_id, ymin, xmin, ymax, xmax]`` (:data:`OBJECT_ROW_FIELDS`), :data:`N_DETECTIONS` of them,
flattened row-major into one 1-D float32 vector of :data:`OBJECTS_SHAPE` = (30,) with one name per
field (:func:`object_feature_names`: ``row0.class_id``, ``row0.ymin``, ..., ``row5.xmax``). Policies
reshape it to ``(..., N, OBJECT_ROW_DIM)`` themselves. Why 1-D: lerobot 0.6.1's
``lerobot-edit-dataset`` (delete_episodes, split, merge) and third-party dataset checkers handle only
1-D vectors outside images; the 2-D (6, 5) layout of datasets built before format version 2 fails
inside lerobot's pandas/arrow code (:func:`objects_shape_problem` names that case).

Why a key of our own and not lerobot's ``observation.environment_state``: lerobot gives
``environment_state`` no layout (datasets put arbitrary sim state there: object poses, velocities,
...) and its policies treat it as one more vector (ACT and diffusion normalise it with mean/std and
encode it). A policy that needs LP's detection layout cannot safely assume it under that key;
``observation.objects`` says what it holds (raw class ids and [0, 1] boxes, never normalised), and
lerobot types it as a STATE input like any other ``observation.*`` key.
"""

OBS_OBJECTS = "observation.objects"
"""The lang_tabletop env's and the datasets' detection rows: a 1-D vector of :data:`OBJECTS_SHAPE` floats."""

TOP_CAMERA = "observation.images.top"
"""The env's top camera, the one the sim's oracle detector renders the detection rows from."""

OBJECT_ROW_FIELDS = ("class_id", "ymin", "xmin", "ymax", "xmax")
"""One detection row (LanguagePolicies' layout): the catalog class id, then the box in [0, 1] image units."""

OBJECT_ROW_DIM = len(OBJECT_ROW_FIELDS)
"""5 numbers per detection row."""

N_DETECTIONS = 6
"""LanguagePolicies' detector slots: the rows of ``observation.objects`` in the env and our datasets."""

OBJECTS_SHAPE = (N_DETECTIONS * OBJECT_ROW_DIM,)
"""The feature shape of ``observation.objects``: (30,), the rows flattened row-major."""

N_CLASS_IDS = 24
"""Detection class ids 0..23: 0 = empty row / other object, 1..20 bowls, 21..23 cups."""


def object_feature_names(n_rows: int = N_DETECTIONS) -> list[str]:
    """One name per value of the flattened rows: ``row0.class_id``, ``row0.ymin``, ..., ``row5.xmax``."""
    return [f"row{row}.{name}" for row in range(n_rows) for name in OBJECT_ROW_FIELDS]


def objects_shape_problem(shape) -> str | None:
    """Why a feature of ``shape`` cannot be ``observation.objects`` (one line), or None if it can.

    A 2-D shape is a dataset (or checkpoint) built by lerobot-lang before format version 2.
    """
    shape = [int(n) for n in shape]
    if len(shape) >= 2:
        return (f"{OBS_OBJECTS} is {shape}: this dataset was built by an older lerobot-lang (2-D detections); "
                "rebuild it with lerobot-lang build ... (it stores the rows as a 1-D vector of "
                f"{OBJECTS_SHAPE[0]} since format version 2)")
    if len(shape) != 1 or shape[0] < OBJECT_ROW_DIM or shape[0] % OBJECT_ROW_DIM:
        return (f"{OBS_OBJECTS} must be a 1-D vector of detection rows, {OBJECT_ROW_DIM} values each "
                f"{list(OBJECT_ROW_FIELDS)} (ours: {list(OBJECTS_SHAPE)}), got shape {shape}")
    return None
