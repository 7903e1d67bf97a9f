"""The training-free floor of a prepared benchmark, as a committed record (one owner).

    <root>/floors/<descriptor>-<prepared sha256, 12 digits>.json

``clpr baseline PREPARED --record RESULTS`` writes it: each environment's Recall@1 with a
training-free descriptor (ring-height by default) on the prepared data whose identity result
records carry (``definition.prepared_sha256``). A step has learnt only when its own
environment ends above this floor; ``clpr.results.plateau.levelling`` reads it so.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

from clpr.errors import ClprError
from clpr.io.atomic import write_text

FORMAT, VERSION = "clpr-floor", 1
FOLDER = "floors"


@dataclass(frozen=True)
class FloorRecord:
    prepared_sha256: str
    descriptor: str
    recall_at_1: dict[str, float]  # environment -> %
    produced: dict = field(default_factory=dict)  # date, clpr commit, machine

    def path(self, root: Path) -> Path:
        name = f"{self.descriptor.replace(':', '-')}-{self.prepared_sha256[:12]}.json"
        return Path(root) / FOLDER / name

    def to_json(self) -> str:
        data = {"format": FORMAT, "version": VERSION, **asdict(self)}
        return json.dumps(data, indent=1, sort_keys=True) + "\n"

    @classmethod
    def from_json(cls, text: str, where: str) -> FloorRecord:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ClprError(f"{where}: not a floor record ({exc.msg}, line {exc.lineno})") from None
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            raise ClprError(f"{where}: not a floor record (format is not '{FORMAT}')")
        if data.get("version") != VERSION:
            raise ClprError(f"{where}: floor record version {data.get('version')}, "
                            f"this clpr reads {VERSION}")  # fmt: skip
        try:
            recall = {str(k): float(v) for k, v in data["recall_at_1"].items()}
            out = cls(str(data["prepared_sha256"]), str(data["descriptor"]), recall,
                      dict(data.get("produced") or {}))  # fmt: skip
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise ClprError(f"{where}: floor record with a missing or bad key ({exc})") from None
        bad = [env for env, value in recall.items() if not math.isfinite(value)]
        if bad or not recall:
            raise ClprError(f"{where}: floor record without a finite Recall@1 for "
                            f"{', '.join(bad) or 'any environment'}")  # fmt: skip
        return out


def put(record: FloorRecord, root: Path) -> Path:
    """Write atomically; a file already there with other numbers is refused, not replaced."""
    path = record.path(root)
    if path.is_file():
        old = read(path)
        if old.recall_at_1 == record.recall_at_1:
            return path
        raise ClprError(f"{path}: already records other numbers for this data; remove it to "
                        f"record the floor again")  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text(path, record.to_json())
    return path


def read(path: Path) -> FloorRecord:
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ClprError(f"{path}: cannot read ({exc.strerror})") from None
    return FloorRecord.from_json(text, str(path))


def floors_under(root: Path) -> dict[str, dict[str, float]]:
    """{prepared sha256: {environment: floor}}: the highest training-free Recall@1 recorded for
    each environment of each prepared benchmark (a step must beat every such descriptor)."""
    out: dict[str, dict[str, float]] = {}
    for path in sorted((Path(root) / FOLDER).glob("*.json")):
        record = read(path)
        envs = out.setdefault(record.prepared_sha256, {})
        for env, value in record.recall_at_1.items():
            envs[env] = max(value, envs.get(env, -math.inf))
    return out
