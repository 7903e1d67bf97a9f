"""The engine's evaluation of one environment: the method's descriptors of every evaluation
scan (data parallel: each rank describes its shard of a batch, every rank gets all of them),
Recall@1 and Recall@1% over the environment's evaluation sets, and every query's outcome."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np
import torch

from clpr.engine import distributed as ddp
from clpr.engine.descriptors import DescriptorCache
from clpr.eval.runner import evaluate_environment, evaluate_with_outcomes
from clpr.models.describe import eval_mode, on_device
from clpr.training.mixing import Environment


@dataclass
class Evaluation:
    method: object  # its ``describe(model, teacher, clouds)`` makes the descriptor
    device: torch.device
    batch: int
    world: ddp.World = field(default_factory=ddp.World)

    def environment(
        self,
        model,
        teacher,
        env: Environment,
        cache: Optional[DescriptorCache] = None,
        record: Optional[Callable] = None,
        remember: bool = True,
    ) -> tuple[float, float]:
        """(Recall@1, Recall@1%) (%) of ``env``: means over its evaluation sets (Recall@1% is
        NaN for single-session evaluation). ``cache``: last step's descriptors serve as the
        teacher's, this step's are recorded (``clpr.engine.descriptors``). ``record(eval_set,
        root, result, outcomes)``: every query's top-1 outcome, from the same descriptors.
        ``remember=False`` (a learning-curve point): the cache answers for the teacher but keeps
        none of the model's descriptors."""
        described, old = model, teacher
        if cache is not None:
            described = cache.recording(model) if remember else model
            old = cache.replaying(teacher)

        def sharded(x: torch.Tensor) -> torch.Tensor:  # each rank its share of the batch
            return ddp.sharded_rows(lambda part: self.method.describe(described, old, part), x,
                                    self.world)  # fmt: skip

        describe = on_device(sharded, self.device)

        results = []
        # eval mode for both: fusion describes with the previous model's running statistics
        with eval_mode(model, teacher), torch.no_grad():
            for es, root in env.evals:
                if record is None:  # e.g. a learning-curve point: the metrics only
                    results.append(evaluate_environment(es, root, describe, self.batch))
                    continue
                result, outcomes = evaluate_with_outcomes(es, root, describe, self.batch)
                record(es, root, result, outcomes)
                results.append(result)
        return (
            float(np.mean([r.recall_at_1 for r in results])),
            float(np.mean([r.recall_at_1pct for r in results])),
        )
