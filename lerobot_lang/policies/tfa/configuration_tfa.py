"""Configuration of TFA, Task-Focused Attention (``--policy.type=tfa``): seed 001 chapter 4 (Pay Attention!, CVPR 2019).

E(x, I_c) -> z (eq 4.1); G(z) = (x', m') reconstructs the frame and the teacher-masked frame
(eqs 4.2-4.8); D sees real and generated frames and masked frames. The teacher is offline in the
paper ("one can even use annotated images", Sec. "Teacher Network for TFA"): ``teacher="box"``
masks the frame with the target's detection box from the sim's segmentation render (box-level
segmentation); ``teacher="learned"`` trains a task attention network (ASOR-EA's, eqs 5.8-5.10) on
its own losses (L1 + shape/colour classification of the attention-pooled features, as the
teacher's classifier in [2]) and uses its masked frame, detached, as m. At inference the teacher
is not used. The box teacher needs detections (``observation.objects``, our sim): on a dataset
without them the teacher defaults to "learned", and an explicit ``teacher="box"`` fails when the
config is validated, naming ``--policy.teacher=learned``. Shared fields and sizes: ``VaeGanMdnBaseConfig``.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig

from lerobot_lang.policies.common.vaegan.configuration_vaegan_base import (
    VaeGanMdnBaseConfig,
)

TEACHERS = ("box", "learned")


@PreTrainedConfig.register_subclass("tfa")
@dataclass
class TFAConfig(VaeGanMdnBaseConfig):
    """TFA: text-conditioned VAE-GAN that also generates the teacher's masked frame."""

    teacher: str | None = None
    """Where m comes from: "box" (the target's detection box, a box-level segmentation; needs
    ``observation.objects`` and ``task_code="parse"``) or "learned". None: "box" when the task is parsed
    against detections (our sim), else "learned"; resolved when the policy is built (saved in config.json)."""
    attention_widths: tuple[int, int] = (16, 32)
    """Conv widths of the learned teacher's feature tower."""
    attention_dim: int = 32
    """d_psi of the learned teacher (eq 5.8)."""
    attention_grid: int = 16
    """The learned teacher's map is attention_grid x attention_grid cells (ASOR 16x16)."""
    attention_threshold: float = 0.5
    """t of eq 5.10 for the learned teacher."""
    teacher_l1_weight: float = 2.0
    """Weight of the learned teacher's mean attention (L1)."""
    teacher_class_weight: float = 1.0
    """Weight of the learned teacher's shape + colour cross-entropy."""

    def __post_init__(self):
        super().__post_init__()
        if self.teacher is not None and self.teacher not in TEACHERS:
            raise ValueError(f"teacher must be one of {TEACHERS}, got {self.teacher!r}")

    def validate_features(self) -> None:
        super().validate_features()
        if self.teacher is None:
            self.teacher = "box" if self.task_code == "parse" else "learned"
        if self.teacher == "box" and self.task_code != "parse":
            raise ValueError("tfa's teacher=box masks the frame with the target's detection box: it needs the "
                             "detections observation.objects (and task_code=parse), which this dataset does not "
                             "have; use --policy.teacher=learned")
