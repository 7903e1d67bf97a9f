"""The evaluation's descriptor cache: the trained model's descriptors of the evaluation clouds
from one step's evaluation, replayed as the *teacher's* at the next step's.

A fusing method (KDF) describes a scan as teacher(x) (+) model(x); the teacher of step t is
exactly the model that step t-1 evaluated (frozen, in eval mode), so its half is what step t-1
already computed — reusing it halves the evaluation. The cache belongs to the engine's
evaluation, not to the method: ``Method.describe`` stays a pure function (a recogniser querying
scans for days keeps nothing), and the engine drops all but one step's worth after each step.
Keys are a hash of the clouds' bytes, so a batch not seen last step runs the teacher, once per
step: the teacher is frozen for the whole step, so what it computed for a learning-curve point
answers the later points and the step's own evaluation (the same bits: the same frozen model on
the same batch).
"""

from __future__ import annotations

import hashlib

import torch

from clpr.models.output import ModelOutput


def _key(clouds: torch.Tensor) -> bytes:
    return hashlib.blake2b(clouds.detach().cpu().numpy().tobytes(), digest_size=16).digest()


class DescriptorCache:
    def __init__(self) -> None:
        self.previous: dict[bytes, torch.Tensor] = {}  # last step's model = this step's teacher
        self.current: dict[bytes, torch.Tensor] = {}
        self.teacher_now: dict[bytes, torch.Tensor] = {}  # the teacher's, run this step

    def recording(self, model):
        """``model`` whose outputs are remembered for the next step."""

        def forward(clouds: torch.Tensor) -> ModelOutput:
            out = model(clouds)
            self.current[_key(clouds)] = out.embedding.detach()
            return out

        return forward

    def replaying(self, teacher):
        """``teacher`` answered from last step's records where they exist (same device)."""
        if teacher is None:
            return None

        def forward(clouds: torch.Tensor) -> ModelOutput:
            key = _key(clouds)
            old = self.previous.get(key, self.teacher_now.get(key))
            if old is None or old.device != clouds.device:
                out = teacher(clouds)
                self.teacher_now[key] = out.embedding.detach()
                return out
            return ModelOutput(old)

        return forward

    def advance(self) -> None:
        """After a step's evaluation: its records serve the next step; older ones are dropped."""
        self.previous, self.current, self.teacher_now = self.current, {}, {}

    def __len__(self) -> int:
        return len(self.previous) + len(self.current) + len(self.teacher_now)
