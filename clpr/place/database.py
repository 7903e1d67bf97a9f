"""A database of places: descriptors, positions and names, with a faiss index, saved as one
versioned ``.npz`` file (the faiss index serialised into it).

Search is exact (``IndexFlatL2``, what the evaluation uses) or approximate (``hnsw``: faiss'
``IndexHNSWFlat``, a graph index whose queries cost ~log N instead of N, for city-scale maps;
it may miss the true nearest neighbour now and then — docs/benchmarks.md gives the measured recall
against exact search)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import NamedTuple

import faiss
import numpy as np

from clpr.errors import ClprError
from clpr.io.atomic import atomic_write
from clpr.io.versioned_npz import read_versioned_npz

FORMAT = "clpr.place_database"
VERSION = 1
SEARCHES = ("exact", "hnsw")
# HNSW graph degree and beam widths: faiss' usual choices for ~100-1000-d float descriptors.
HNSW_NEIGHBOURS, HNSW_EF_CONSTRUCTION, HNSW_EF_SEARCH = 32, 80, 64


class Match(NamedTuple):
    """One retrieved place; unpacks as ``index, distance, position, name``."""

    index: int  # row in the database
    distance: float  # Euclidean distance between descriptors
    position: tuple[float, float] | None  # the database place's position, if known
    name: str  # the database scan's name (its file, when built from files)


def check_search(search: str, key: str = "search") -> str:
    if search not in SEARCHES:
        raise ClprError(f"{key}: unknown '{search}' (choose from {', '.join(SEARCHES)})")
    return search


def _faiss_index(dim: int, search: str):
    if check_search(search) == "exact":
        return faiss.IndexFlatL2(dim)
    index = faiss.IndexHNSWFlat(dim, HNSW_NEIGHBOURS)
    index.hnsw.efConstruction = HNSW_EF_CONSTRUCTION
    index.hnsw.efSearch = HNSW_EF_SEARCH
    return index


class PlaceDatabase:
    """Euclidean nearest neighbours over place descriptors: exact (faiss ``IndexFlatL2``) or
    approximate (``search="hnsw"``)."""

    def __init__(
        self,
        descriptors,
        positions=None,
        names=None,
        meta: dict | None = None,
        search: str = "exact",
    ):
        self.descriptors = np.ascontiguousarray(descriptors, dtype=np.float32)
        if self.descriptors.ndim != 2 or len(self.descriptors) == 0:
            raise ClprError(
                f"a place database needs (N, D) descriptors, got {self.descriptors.shape}"
            )
        n = len(self.descriptors)
        self.positions = (
            np.full((n, 2), np.nan) if positions is None else np.asarray(positions, np.float64)
        )
        if self.positions.shape != (n, 2):
            raise ClprError(f"positions must be ({n}, 2), got {self.positions.shape}")
        self.names = [str(i) for i in range(n)] if names is None else [str(x) for x in names]
        if len(self.names) != n:
            raise ClprError(f"{len(self.names)} names for {n} descriptors")
        # which model built it: run, step and weights (``PlaceRecognizer.meta``), and the width
        self.meta = {**(meta or {}), "search": search, "descriptor_dim": self.dim}
        self.index = _faiss_index(self.descriptors.shape[1], search)
        self.index.add(self.descriptors)

    def __len__(self) -> int:
        return len(self.descriptors)

    @property
    def dim(self) -> int:
        return self.descriptors.shape[1]

    @property
    def search_kind(self) -> str:
        return self.meta.get("search", "exact")  # files written before HNSW existed: exact

    @property
    def ef_search(self) -> int | None:
        """HNSW's query beam width (None for exact search): wider finds the true nearest place
        more often and costs more per query (docs/benchmarks.md#place-recognition). Saved
        with the file."""
        return int(self.index.hnsw.efSearch) if self.search_kind == "hnsw" else None

    @ef_search.setter
    def ef_search(self, value: int) -> None:
        if self.search_kind != "hnsw":
            raise ClprError("ef_search: only an hnsw place database has a beam (this one is exact)")
        if int(value) < 1:
            raise ClprError(f"ef_search: must be >= 1, got {value}")
        self.index.hnsw.efSearch = int(value)

    def search(self, queries: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
        """(distances, indices), each (Q, k), nearest first."""
        queries = np.ascontiguousarray(np.atleast_2d(queries), dtype=np.float32)
        if queries.shape[1] != self.dim:
            raise ClprError(
                f"query descriptors have {queries.shape[1]} dims, the database {self.dim}"
            )
        squared, idx = self.index.search(queries, min(k, len(self)))
        return np.sqrt(np.maximum(squared, 0.0)), idx

    def matches(self, query: np.ndarray, k: int = 1) -> list[Match]:
        dist, idx = self.search(query, k)
        out = []
        for d, i in zip(dist[0], idx[0]):
            if i < 0:  # faiss' "no result" (fewer neighbours found than asked): not a place
                continue
            p = self.positions[i]
            pos = None if np.isnan(p).any() else (float(p[0]), float(p[1]))
            out.append(Match(int(i), float(d), pos, self.names[i]))
        return out

    # -- one file ---------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        index = faiss.serialize_index(self.index)
        meta = {"format": FORMAT, "version": VERSION, **self.meta, "faiss_sha256": _sha(index)}
        with atomic_write(path, "wb") as handle:
            np.savez(
                handle,
                meta=np.array(json.dumps(meta)),
                descriptors=self.descriptors,
                positions=self.positions,
                names=np.array(self.names),
                faiss_index=index,
            )
        return path

    @staticmethod
    def load(path: str | Path) -> "PlaceDatabase":
        path = Path(path)
        meta, arrays = read_versioned_npz(path, "place database")
        missing = [
            k for k in ("descriptors", "positions", "names", "faiss_index") if k not in arrays
        ]
        if missing:
            raise ClprError(f"{path}: not a clpr place database (no '{missing[0]}' array)")
        if meta.get("format") != FORMAT:
            raise ClprError(f"{path}: not a clpr place database (format {meta.get('format')!r})")
        if meta.get("version") != VERSION:
            raise ClprError(
                f"{path}: place database version {meta.get('version')}, this clpr reads {VERSION}"
            )
        db = PlaceDatabase.__new__(PlaceDatabase)
        db.descriptors = arrays["descriptors"]
        db.positions = arrays["positions"]
        db.names = [str(x) for x in arrays["names"]]
        db.meta = {k: v for k, v in meta.items() if k not in ("format", "version", "faiss_sha256")}
        if db.search_kind not in SEARCHES:
            raise ClprError(f"{path}: unknown search '{db.search_kind}' in the place database")
        stored = meta.get("faiss_sha256")
        if stored is not None and stored != _sha(arrays["faiss_index"]):
            raise ClprError(f"{path}: its faiss index is damaged (checksum mismatch); rebuild it "
                            f"with clpr index")  # fmt: skip
        try:
            db.index = faiss.deserialize_index(arrays["faiss_index"])
        except RuntimeError:
            raise ClprError(f"{path}: its faiss index is damaged (faiss cannot read it)") from None
        if db.index.ntotal != len(db.descriptors):
            raise ClprError(
                f"{path}: faiss index holds {db.index.ntotal} vectors, "
                f"{len(db.descriptors)} descriptors"
            )
        if stored is None:  # written before the checksum: the index must find its own places
            _check_finds_itself(db, path)
        return db


def _sha(index: np.ndarray) -> str:
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(index).tobytes()).hexdigest()


def _check_finds_itself(db: "PlaceDatabase", path: Path) -> None:
    rows = np.unique(np.linspace(0, len(db) - 1, min(len(db), 16)).astype(int))
    dist, idx = db.search(db.descriptors[rows], 1)
    scale = float(np.linalg.norm(db.descriptors[rows], axis=1).max()) or 1.0
    if (idx[:, 0] < 0).any() or float(dist.max()) > 1e-3 * scale:
        raise ClprError(f"{path}: its faiss index does not match its descriptors (damaged); "
                        f"rebuild it with clpr index")  # fmt: skip
