"""The task as the VAE-GAN family sees it: the target object's class, as a one-hot and as labels.

The four policies are conditioned on the *target object*, not on the words: the sentence is parsed
with :func:`lerobot_lang.language.parser.parse_command` against the scene that the detection rows
``observation.objects`` describe (``[class_id, ymin, xmin, ymax, xmax]``, class 0 = empty row), and
the target's catalog class id (1..23) becomes

* ``task_one_hot``: one-hot over the catalog's 23 classes (the "[56]" baseline's task one-hot, the
  text input I_c of TFA (eq 4.1) and ASOR (E(O, T), eq 5.7));
* ``object_labels``: the (shape, colour) labels that the discriminator (eqs 4.2/5.1) and ASOR-EA's
  attention classifier (Sec. "ASOR with Explicit Attention") predict. "Shape" is the catalog's
  kind/shape/size (4 bowl kinds + cup), "colour" one of its 5 colours.

That is ``task_code="parse"``, our sim's default. Any other LeRobot dataset has no detections:
``task_code="task_index"`` codes the task from the instruction alone, as ASOR and Pay-Attention do
(a one-hot over the task vocabulary): :class:`TaskVocabulary` is lerobot's task table
(``meta/tasks``, in ``task_index`` order), kept in the config. A sentence that is not in the table
(at inference) takes the code of its nearest training task by MiniLM sentence similarity
(:func:`~lerobot_lang.policies.common.text_encoding.mean_token_embeddings`, cosine), with one
warning per new sentence; a sentence sharing no known token with any task takes task 0's code.
"""

from __future__ import annotations

import logging
from functools import lru_cache

import torch

from lerobot_lang.language.catalog import (
    BOWL_COLORS,
    SHAPES,
    SIZES,
    all_bowls,
    all_cups,
    object_from_class_id,
)
from lerobot_lang.language.parser import parse_command

N_CLASSES = 23
CATALOG = all_bowls() + all_cups()
SHAPE_NAMES = tuple(f"{size} {shape} bowl" for shape in SHAPES for size in SIZES) + ("cup",)
COLOUR_NAMES = BOWL_COLORS
N_SHAPES = len(SHAPE_NAMES)
N_COLOURS = len(COLOUR_NAMES)


@lru_cache(maxsize=8192)
def target_class_id(sentence: str, scene_ids: tuple[int, ...]) -> int:
    """Catalog class id of the object ``sentence`` asks for, among the detected ``scene_ids``.

    A hidden object's detection row is all zeros (e.g. a cup under the gripper), so when the scene
    cannot resolve the sentence it is resolved against the whole catalog (unique for cups, which
    differ by colour; a bowl needs to be named unambiguously then).
    """
    scene = [object_from_class_id(i) for i in sorted(set(scene_ids)) if i > 0]
    for objects in (scene, CATALOG):
        try:
            return objects[parse_command(sentence, objects).target_index].class_id
        except ValueError as error:
            problem = error
    raise ValueError(f"cannot find the target of task {sentence!r} among detected classes "
                     f"{[o.class_id for o in scene]} or the catalog: {problem}")


def target_class_ids(tasks: list[str], objects: torch.Tensor, unresolved: int | None = None) -> torch.Tensor:
    """(B,) class ids of each sentence's target; ``objects`` is (B, ..., 5) detection rows. A sample
    whose target cannot be found (:func:`target_class_id` raises) gets ``unresolved`` when it is
    given, else the error is raised."""
    if len(tasks) != objects.shape[0]:
        raise ValueError(f"got {len(tasks)} task sentences for a batch of {objects.shape[0]}")
    ids = objects[..., 0].round().long().flatten(1).tolist()
    return torch.tensor([_class_id_or(t, tuple(row), unresolved) for t, row in zip(tasks, ids, strict=True)],
                        device=objects.device)


def _class_id_or(sentence: str, scene_ids: tuple[int, ...], unresolved: int | None) -> int:
    try:
        return target_class_id(sentence, scene_ids)
    except ValueError:
        if unresolved is None:
            raise
        return unresolved


def task_one_hot(class_ids: torch.Tensor) -> torch.Tensor:
    """(B, 23) float one-hot of class ids 1..23."""
    return torch.nn.functional.one_hot(class_ids - 1, N_CLASSES).float()


def object_labels(class_ids: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(shape, colour) labels in ``[0, N_SHAPES)`` x ``[0, N_COLOURS)`` for class ids 1..23."""
    shapes, colours = [], []
    for class_id in class_ids.tolist():
        obj = object_from_class_id(class_id)
        shapes.append(SHAPE_NAMES.index(f"{obj.size} {obj.shape} bowl") if obj.kind == "bowl" else SHAPE_NAMES.index("cup"))
        colours.append(COLOUR_NAMES.index(obj.color))
    return torch.tensor(shapes, device=class_ids.device), torch.tensor(colours, device=class_ids.device)


def target_box_masks(objects: torch.Tensor, class_ids: torch.Tensor, height: int, width: int) -> torch.Tensor:
    """(B, 1, H, W) binary masks of the target's detection box (all zero if it is not detected).

    TFA's teacher-masked frame m (Fig. 4.3) from the sim's segmentation: our detection rows are the
    boxes of a segmentation render, so this is a box-level segmentation of the target.
    """
    rows = objects[..., 1:5].float()  # (B, N, 4) normalised [ymin, xmin, ymax, xmax]
    is_target = (objects[..., 0].round().long() == class_ids[:, None]).float()  # (B, N)
    ys = (torch.arange(height, device=objects.device) + 0.5) / height
    xs = (torch.arange(width, device=objects.device) + 0.5) / width
    inside_y = (ys[None, None, :] >= rows[..., 0:1]) & (ys[None, None, :] <= rows[..., 2:3])  # (B, N, H)
    inside_x = (xs[None, None, :] >= rows[..., 1:2]) & (xs[None, None, :] <= rows[..., 3:4])  # (B, N, W)
    boxes = inside_y[..., :, None].float() * inside_x[..., None, :].float()  # (B, N, H, W)
    return (boxes * is_target[..., None, None]).amax(dim=1, keepdim=True)


class TaskVocabulary:
    """The training dataset's task strings; a sentence's code is its index (nearest task if unseen)."""

    def __init__(self, tasks: list[str]):
        if not tasks:
            raise ValueError("the task vocabulary is empty")
        self.tasks = list(tasks)
        self._index = {task: i for i, task in enumerate(self.tasks)}
        self._task_embeddings: torch.Tensor | None = None

    def __len__(self) -> int:
        return len(self.tasks)

    def index(self, sentence: str) -> int:
        """The task's index; an unseen sentence gets (and keeps) the index of the most similar task."""
        if sentence not in self._index:
            self._index[sentence] = self._nearest(sentence)
        return self._index[sentence]

    def indices(self, sentences: list[str], device=None) -> torch.Tensor:
        return torch.tensor([self.index(s) for s in sentences], dtype=torch.long, device=device)

    def one_hot(self, sentences: list[str], device=None) -> torch.Tensor:
        return torch.nn.functional.one_hot(self.indices(sentences, device), len(self.tasks)).float()

    def _nearest(self, sentence: str) -> int:
        from lerobot_lang.policies.common.text_encoding import mean_token_embeddings

        if self._task_embeddings is None:
            self._task_embeddings = torch.nn.functional.normalize(mean_token_embeddings(self.tasks), dim=-1)
        query = torch.nn.functional.normalize(mean_token_embeddings([sentence]), dim=-1)[0]
        similarity = self._task_embeddings @ query
        best = int(similarity.argmax()) if bool(similarity.abs().max() > 0) else 0
        logging.getLogger(__name__).warning(
            "task %r is not one of the %d training tasks: using the code of the most similar one, %r",
            sentence, len(self.tasks), self.tasks[best])
        return best
