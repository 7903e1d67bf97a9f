"""A new continual method in one file: keep new embeddings close to the old model's.

Put this file in ``clpr/methods/`` and nothing else changes: the registry finds it
(``clpr list methods`` shows ``my-l2``; ``clpr train method.name=my-l2
method.params.weight=0.5`` validates its parameters against ``Params``). Run as a script, it
registers itself and trains two steps of a protocol with it:

    python examples/my_l2.py --prepared data/synth-tiny-prepared --out runs/my-l2
"""

from __future__ import annotations

from dataclasses import dataclass

from clpr.methods.base import Method, StepContext, teacher_embedding
from clpr.registry import register


@register("methods", "my-l2")
class MyL2(Method):
    """Keep new embeddings close to the old model's on the mixed (new + memory) batch."""

    @dataclass
    class Params:
        weight: float = 1.0

    def loss_terms(self, batch, out, ctx: StepContext):
        if ctx.teacher is None:  # step 1: metric learning only
            return {}
        old = teacher_embedding(ctx, batch)
        return {"l2": self.params.weight * (out.embedding - old).pow(2).sum(1).mean()}


def main() -> None:
    import argparse
    from pathlib import Path

    from clpr.config import load_config
    from clpr.engine.train import run_protocol
    from clpr.protocol import load_protocol

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--prepared", type=Path, required=True, help="a clpr prepare folder")
    parser.add_argument("--out", type=Path, required=True, help="the run folder to create")
    parser.add_argument("--protocol", default="synth-2step")
    parser.add_argument("overrides", nargs="*", help="config overrides key.sub=value")
    args = parser.parse_args()
    cfg = load_config(None, ["method.name=my-l2", *args.overrides])
    recall = run_protocol(cfg, load_protocol(args.protocol), args.prepared, args.out)
    print("Recall@1 after each step (rows) on each environment (columns):")
    print(recall.round(1))


if __name__ == "__main__":
    main()
