"""Request and response shapes of the API, separate from the tables (``RunCreate`` in, ``RunPublic`` out)."""

from __future__ import annotations

from datetime import datetime
from typing import TYPE_CHECKING, Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, create_model, model_validator

from core.catalog import catalog
from server.api.params import MAX_ID

if TYPE_CHECKING:
    # A Literal built at run time is opaque to type checkers: they see the closed sets as strings.
    Kitchen = str
    Target = str
    Method = str
    Preset = str
else:
    Kitchen = Literal[catalog().kitchen_names]
    Target = Literal[tuple(dict.fromkeys(t for targets in catalog().targets.values() for t in targets))]
    Method = Literal[catalog().method_names]
    Preset = Literal[catalog().preset_names]
Phase = Literal["random", "explore", "goal"]
Features = Literal["tcn", "change", "world_model", "pixels"]
StatusName = Literal["queued", "running", "stopped", "interrupted", "finished", "failed"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class _Public(BaseModel):
    model_config = ConfigDict(from_attributes=True)


def _check_target(kitchen: str, target: str) -> None:
    targets = catalog().targets[kitchen]
    if target not in targets:
        raise ValueError(f"target {target!r} is not in {kitchen}; choose one of {', '.join(targets)}")


def per_kitchen(model: type[BaseModel]) -> Any:
    """``model`` as a union discriminated by ``kitchen``, one member per kitchen whose ``target`` is that
    kitchen's own: the OpenAPI document then allows exactly the (kitchen, target) pairs the lab accepts.
    Each member is a subclass of ``model``, so the services take them as ``model``."""
    members = []
    for kitchen, targets in catalog().targets.items():
        fields: dict[str, Any] = {"kitchen": (Literal[kitchen], ...), "target": (Literal[targets], ...)}
        members.append(create_model(f"{model.__name__}{kitchen.capitalize()}", __base__=model,
                                    __doc__=model.__doc__, **fields))
    return Annotated[Union[tuple(members)], Field(discriminator="kitchen")]  # noqa: UP007 - a union built at run time


class Health(BaseModel):
    status: Literal["ok"]
    version: str
    database: str
    workers: int
    live_jobs: int
    viser: str
    viser_port: int


class CatalogKitchen(BaseModel):
    name: str
    targets: list[str] = Field(description="the kitchen's objects (visual priors), in object-state order")


class CatalogEntry(BaseModel):
    name: str
    description: str


class CatalogPublic(BaseModel):
    """What the lab offers: the kitchens with their targets, the methods, the presets (the quickest first)."""

    kitchens: list[CatalogKitchen]
    methods: list[CatalogEntry]
    presets: list[CatalogEntry]


class OperatorPublic(_Public):
    id: int
    name: str
    created_at: datetime


# Runs


class RunCreate(_Strict):
    """One run per (method, seed) pair: several methods or seeds at once give a side-by-side comparison."""

    kitchen: Kitchen
    target: Target
    method: Method | None = None
    methods: list[Method] = Field(default_factory=list, max_length=5)
    preset: Preset = "smoke"
    seed: int | None = Field(default=None, ge=0, le=2**31 - 1)
    seeds: list[int] = Field(default_factory=list, max_length=16)
    trajectories: int | None = Field(
        default=None, ge=1, le=10_000, description="total trajectories, the random phase included (preset's otherwise)"
    )
    name: str = Field(default="", max_length=128)
    start: bool = True
    robots: int | None = Field(
        default=None, ge=1, le=64, description="sample each run with this many robots (a fleet of Ray actors on the "
        "lab's Ray cluster, ALAN_RAY_ADDRESS) feeding one trainer; the run's own loop otherwise")

    @model_validator(mode="after")
    def _consistent(self) -> RunCreate:
        _check_target(self.kitchen, self.target)
        if self.method is None and not self.methods:
            raise ValueError("give a method or a list of methods")
        if self.robots is not None and not self.start:
            raise ValueError("robots sample a run started at once (start: true)")
        if any(seed < 0 or seed > 2**31 - 1 for seed in self.seeds):
            raise ValueError("seeds are integers in [0, 2**31 - 1]")
        return self

    def pairs(self) -> list[tuple[str, int]]:
        methods = list(dict.fromkeys(([self.method] if self.method else []) + self.methods))
        seeds = list(dict.fromkeys(([self.seed] if self.seed is not None else []) + self.seeds)) or [0]
        return [(method, seed) for method in methods for seed in seeds]


if TYPE_CHECKING:
    RunCreateBody = RunCreate
else:
    RunCreateBody = per_kitchen(RunCreate)


class RunPublic(_Public):
    id: int
    name: str
    kitchen: str
    target: str
    method: str
    preset: str
    seed: int
    status: StatusName
    progress: float
    error: str | None
    trajectory_count: int = 0
    total_trajectories: int = 0
    success_count: int = 0
    """Successes by the oracle (the simulator's detector)."""
    labelled_count: int = 0
    """Trajectories with at least one operator's label."""
    human_success_count: int = 0
    """Successes by the majority of the operators' labels."""
    job_id: int | None = None
    robots: int = 0
    """Robots of a sampling fleet (``alan explore --robots N``) that stored its trajectories; 0 when the run's own
    sampler did."""
    operator: str | None = None
    """The operator who created the run (null: from the command line, or stored before runs recorded it)."""
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None


class RobotPublic(BaseModel):
    """One robot of a sampling fleet, as its run's trajectories record it."""

    robot: int
    trajectories: int
    weights_version: int | None
    """The newest version of the trainer's weights it acted with (0: the initial ones)."""


class CheckpointPublic(_Public):
    step: int
    path: str
    created_at: datetime


class RunDetail(RunPublic):
    config: dict[str, Any]
    checkpoints: int = 0
    robot_counts: list[RobotPublic] = []
    """The fleet's robots by number (empty for a run sampled by its own loop)."""


# Trajectories and labels


class LabelSet(_Strict):
    success: bool
    note: str = Field(default="", max_length=2000)


class LabelPublic(_Public):
    trajectory_id: int
    labeller: str
    success: bool
    note: str
    created_at: datetime


class TrajectoryPublic(_Public):
    id: int
    run_id: int
    index: int
    phase: str
    length: int
    height: int
    width: int
    change_total: float
    success: bool
    event: str | None
    method: str = ""
    labels: int = 0
    my_label: LabelPublic | None = None
    created_at: datetime


class TrajectoryDetail(TrajectoryPublic):
    events: dict[str, Any]
    info: dict[str, Any]
    change_sum: list[float]
    predicted_reward: list[float] | None
    all_labels: list[LabelPublic] = Field(default_factory=list)


class TrajectoryPage(BaseModel):
    items: list[TrajectoryPublic]
    total: int
    limit: int
    offset: int


class LabellerAgreement(BaseModel):
    labeller: str
    labels: int
    successes: int
    oracle_agreement: float | None
    oracle_kappa: float | None


class PairAgreement(BaseModel):
    first: str
    second: str
    common: int
    agreement: float | None
    kappa: float | None


class Agreement(BaseModel):
    labellers: list[LabellerAgreement]
    pairs: list[PairAgreement]


# Goals and reaching


class GoalCapture(_Strict):
    """Capture a goal in the simulator: the scripted expert drives the target object to its goal state."""

    kitchen: Kitchen
    target: Target
    name: str = Field(default="", max_length=128)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)

    @model_validator(mode="after")
    def _consistent(self) -> GoalCapture:
        _check_target(self.kitchen, self.target)
        return self


if TYPE_CHECKING:
    GoalCaptureBody = GoalCapture
else:
    GoalCaptureBody = per_kitchen(GoalCapture)


class GoalPublic(_Public):
    id: int
    name: str
    kitchen: str
    target: str
    source: str
    operator: str | None = None
    """The operator who uploaded or captured it (null: from the command line, or stored before goals recorded it)."""
    created_at: datetime


class GoalChangePublic(BaseModel):
    """What goal reaching's default phi (``change``) compares for a goal: f_c of its image against the frame a
    default reach's first trial starts from (the seeded reset ``start_seed`` of its kitchen). A goal whose image
    sets few cells cannot be told from any frame that disturbed them (docs/science.md §36)."""

    goal_id: int
    cells: int = Field(description="change cells the goal image sets against the start frame")
    of: int = Field(description="cells in the change image (32 x 32)")
    start_seed: int
    image: str = Field(description="the cells tinted over the goal image (PNG)")


class ReachCreate(_Strict):
    """Reach a goal with each run's data: the paper's protocol runs the top 2 retrieved trajectories
    5 times each (10 trials); one job per run."""

    goal_id: int = Field(ge=1, le=MAX_ID)
    run_ids: list[Annotated[int, Field(ge=1, le=MAX_ID)]] = Field(min_length=1, max_length=16)
    top_trajectories: int = Field(default=2, ge=1, le=10)
    executions: int = Field(default=5, ge=1, le=20)
    features: Features = Field(
        default="change", description="goal features phi: environment change (f_c from the start frame), "
        "time-contrastive encoder, the world model's embedding, pixels"
    )
    seed: int = Field(default=0, ge=0, le=2**31 - 1)


class GoalTrialPublic(_Public):
    id: int
    goal_id: int
    run_id: int
    trial: int
    trajectory_id: int | None
    distance: float | None
    oracle_success: bool | None
    human_success: bool | None
    created_at: datetime


# Jobs and metrics


class SegmenterParams(_Strict):
    """Training the robot segmenter takes no parameters."""


class ReproduceParams(_Strict):
    """A reproduction (``alan reproduce``'s): what is left out takes ``core.reproduce.ReproduceConfig``'s default."""

    preset: Preset | None = None
    targets: list[Target] | None = Field(default=None, min_length=1, max_length=6)
    methods: list[Method] | None = Field(default=None, min_length=1, max_length=5)
    seeds: int | None = Field(default=None, ge=1, le=16)
    first_seed: int | None = Field(default=None, ge=0, le=2**31 - 17,
                                   description="the first seed (0 by default): seeds first_seed .. first_seed + seeds - 1")
    trajectories: int | None = Field(default=None, ge=1, le=10_000)
    features: Features | None = None
    name: str | None = Field(default=None, pattern=r"^[A-Za-z0-9_-]{1,64}$",
                             description="the output folder under the data directory (the preset's name by default)")
    reach: bool | None = Field(default=None, description="reach each object's goal with each run (true by default)")
    ray: bool | None = Field(default=None, description="explore each run as a Ray task on the lab's Ray cluster "
                             "(ALAN_RAY_ADDRESS); the lab's own worker threads otherwise")


class SegmenterJobCreate(_Strict):
    kind: Literal["segmenter"]
    params: SegmenterParams = Field(default_factory=SegmenterParams)


class ReproduceJobCreate(_Strict):
    kind: Literal["reproduce"]
    params: ReproduceParams = Field(default_factory=ReproduceParams)


JobCreate = Annotated[SegmenterJobCreate | ReproduceJobCreate, Field(discriminator="kind")]
"""A job that belongs to no run, its parameters typed per kind (runs and goal reaching have their own routes)."""


class ExportCreate(_Strict):
    """A LeRobotDataset v3.0 of these runs' stored trajectories, packed as a tar to download."""

    runs: list[Annotated[int, Field(ge=0, le=MAX_ID)]] = Field(min_length=1, max_length=64)
    video: bool = Field(default=False, description="frames as AV1 video rather than PNG images")
    name: str | None = Field(default=None, pattern=r"^[A-Za-z0-9_-]{1,64}$",
                             description="the dataset's folder in the archive (alan-runs-<ids> otherwise)")


class JobPublic(_Public):
    id: int
    kind: str
    status: StatusName
    run_id: int | None
    params: dict[str, Any]
    result: dict[str, Any] | None
    progress: float
    message: str
    error: str | None
    operator: str | None = None
    """The operator who submitted the job (null: from the command line or the lab itself)."""
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    heartbeat_at: datetime | None


class JobsStarted(BaseModel):
    job_ids: list[int]


class RunCurve(BaseModel):
    run_id: int
    method: str
    kitchen: str
    target: str
    cumulative: list[int]


class MethodCurve(BaseModel):
    method: str
    kitchen: str
    target: str
    runs: int
    mean: list[float]


class Successes(BaseModel):
    source: Literal["oracle", "human"]
    runs: list[RunCurve]
    methods: list[MethodCurve]


class PairedSeed(BaseModel):
    seed: int
    run_id: int
    against_run_id: int
    explored: int = Field(description="explored trajectories compared: the shorter of the two runs'")
    successes: int
    against_successes: int


class PairedComparison(BaseModel):
    preset: str
    kitchen: str
    target: str
    method: str
    against: str
    seeds: list[PairedSeed]
    mean_difference: float = Field(description="mean over seeds of successes minus against_successes")
    p_method_above: float = Field(description="exact one-sided sign-flip p-value of method above against")
    p_against_above: float = Field(description="the same, the other way")


class Paired(BaseModel):
    source: Literal["oracle", "human"]
    comparisons: list[PairedComparison]


class MetricPoint(BaseModel):
    name: str
    step: int
    value: float | None = Field(description="None where the recorded value was not finite")


class ReachCell(BaseModel):
    method: str
    kitchen: str
    target: str
    trials: int
    successes: int
    success_rate: float


class ReachTable(BaseModel):
    source: Literal["oracle", "human"]
    cells: list[ReachCell]
