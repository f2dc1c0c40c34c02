"""The plan of a reproduction: which (object, method, seed) runs, and a manifest that makes it resumable."""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from core.catalog import catalog

MANIFEST_NAME = "manifest.json"


def kitchen_of(target: str) -> str:
    """The kitchen that holds ``target``."""
    offered = catalog().targets
    for kitchen, targets in offered.items():
        if target in targets:
            return kitchen
    raise KeyError(f"unknown target {target!r}; known: {', '.join(t for ts in offered.values() for t in ts)}")


@dataclass(frozen=True)
class RunKey:
    """One exploration run of the reproduction: an object, a method, a seed."""

    target: str
    method: str
    seed: int

    @property
    def kitchen(self) -> str:
        return kitchen_of(self.target)

    @property
    def name(self) -> str:
        return f"{self.target}/{self.method}/seed{self.seed}"


@dataclass(frozen=True)
class ReproduceConfig:
    """What to reproduce: every target x method x seed explored at ``preset`` (``trajectories`` total per
    run, the preset's otherwise), then, with ``reach``, each run reaches its object's captured goal (top
    2 x 5 trials, goal features ``features``). The seeds are ``first_seed`` .. ``first_seed + seeds - 1``, so
    that a grid too long for one machine's session can be run in slices of seeds that each finish."""

    preset: str = "small"
    targets: tuple[str, ...] = ("cabinet", "knife")
    methods: tuple[str, ...] = catalog().method_names
    seeds: int = 2
    first_seed: int = 0
    trajectories: int | None = None
    features: str = "change"
    device: str | None = None
    reach: bool = True

    def __post_init__(self) -> None:
        for target in self.targets:
            kitchen_of(target)
        known = catalog().method_names
        unknown = [method for method in self.methods if method not in known]
        assert not unknown, f"unknown methods {unknown}; known: {sorted(known)}"
        assert self.seeds >= 1, self.seeds
        assert 0 <= self.first_seed and self.first_seed + self.seeds <= 2**31, (self.first_seed, self.seeds)
        assert self.targets and self.methods, (self.targets, self.methods)

    def keys(self) -> list[RunKey]:
        """Runs in the order they are explored: object by object, then seed, then method."""
        return [RunKey(target, method, seed) for target in self.targets for seed in range(self.first_seed, self.first_seed + self.seeds)
                for method in self.methods]

    def identity(self) -> dict[str, Any]:
        """What two invocations must share to continue one reproduction in the same output folder."""
        return {"preset": self.preset, "trajectories": self.trajectories, "features": self.features}


@dataclass
class RunEntry:
    """The manifest's record of one run: its id in the store and which stages have finished."""

    run_id: int
    explored: bool = False
    reached: bool = False
    wall_s: float = 0.0  # exploration's wall time, summed over the sessions that explored the run


@dataclass
class Manifest:
    """``DIR/manifest.json``: the store's run and goal ids of a reproduction and what has finished.

    Written after every stage (atomically: a temporary file, then a rename), so an interrupted
    reproduction continues where it stopped and a finished run is never explored again.
    """

    path: Path
    identity: dict[str, Any]
    runs: dict[str, RunEntry] = field(default_factory=dict)
    goals: dict[str, int] = field(default_factory=dict)

    @classmethod
    def open(cls, out_dir: Path, config: ReproduceConfig) -> Manifest:
        """The manifest in ``out_dir`` (a new one when there is none). Raises ValueError when the folder
        holds a reproduction with another preset, trajectory count or goal features."""
        path = Path(out_dir) / MANIFEST_NAME
        if not path.exists():
            return cls(path=path, identity=config.identity())
        data = json.loads(path.read_text())
        if data["identity"] != config.identity():
            raise ValueError(f"{path} belongs to a reproduction with {data['identity']}, not {config.identity()}; "
                             "use another --out")
        runs = {name: RunEntry(**entry) for name, entry in data["runs"].items()}
        return cls(path=path, identity=data["identity"], runs=runs, goals=dict(data["goals"]))

    def save(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        temporary = self.path.with_suffix(".tmp")
        payload = {"identity": self.identity, "runs": {name: asdict(entry) for name, entry in self.runs.items()},
                   "goals": self.goals}
        temporary.write_text(json.dumps(payload, indent=2, sort_keys=True))
        os.replace(temporary, self.path)
