"""SQLAlchemy 2 typed models of the lab's tables (portable: SQLite by default, PostgreSQL works)."""

from storage.models.base import Base, Status, UtcDateTime, utcnow
from storage.models.goals import Goal, GoalTrial
from storage.models.labels import Label, LabelRevision
from storage.models.operators import Operator
from storage.models.runs import Checkpoint, Job, Metric, Run
from storage.models.trajectories import Frame, Trajectory, TrajectoryArrays

__all__ = [
    "Base",
    "Checkpoint",
    "Frame",
    "Goal",
    "GoalTrial",
    "Job",
    "Label",
    "LabelRevision",
    "Metric",
    "Operator",
    "Run",
    "Status",
    "Trajectory",
    "TrajectoryArrays",
    "UtcDateTime",
    "utcnow",
]
