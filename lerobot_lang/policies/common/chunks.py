"""Which command of the predicted action chunks runs now (FCVN, rvlnbert; config :class:`~.features.ActionChunkFields`)."""

from __future__ import annotations

from lerobot.policies.act.modeling_act import ACTTemporalEnsembler
from torch import Tensor


class ChunkExecutor:
    """One episode's commands from (B, chunk, A) predictions: the first ``n_action_steps`` of a chunk in
    turn, or, with ``temporal_ensemble_coeff``, lerobot's ``ACTTemporalEnsembler`` over a chunk every step."""

    def __init__(self, chunk_size: int, n_action_steps: int, temporal_ensemble_coeff: float | None):
        self.n_action_steps = n_action_steps
        self.queue: list[Tensor] = []
        self.ensembler = None
        if temporal_ensemble_coeff is not None:
            self.ensembler = ACTTemporalEnsembler(temporal_ensemble_coeff, chunk_size)

    @property
    def needs_chunk(self) -> bool:
        """Whether this step's command needs a new prediction (else the queued chunk's next one runs)."""
        return self.ensembler is not None or not self.queue

    def next_command(self, chunk: Tensor | None) -> Tensor:
        """(B, A): this step's command; ``chunk`` (B, chunk, A) is read when :attr:`needs_chunk`."""
        if self.ensembler is not None:
            return self.ensembler.update(chunk)
        if not self.queue:
            self.queue = list(chunk[:, : self.n_action_steps].unbind(1))
        return self.queue.pop(0)
