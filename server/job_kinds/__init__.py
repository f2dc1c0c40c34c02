"""The built-in job kinds: exploration runs, goal reaching, segmenter training, reproductions and exports."""

from __future__ import annotations

from server.job_kinds.explore import EXPLORE
from server.job_kinds.export import EXPORT_LEROBOT
from server.job_kinds.reach import REACH
from server.job_kinds.reproduce import REPRODUCE
from server.job_kinds.segmenter import SEGMENTER
from server.jobs import register_job_kind


def register_builtin_kinds() -> None:
    """Register every job kind this build provides with the job manager's registry."""
    for kind in (EXPLORE, REACH, SEGMENTER, REPRODUCE, EXPORT_LEROBOT):
        register_job_kind(kind)
