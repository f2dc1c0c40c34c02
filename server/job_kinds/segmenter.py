"""The "segmenter" job kind: train the robot segmenter m_phi once, so exploration runs find it ready."""

from __future__ import annotations

from typing import Any

from server.job_kinds.results import jsonable
from server.jobs import JobContext, JobKind
from server.settings import Settings


def run_segmenter(context: JobContext) -> dict[str, Any]:
    """Load the lab's segmenter, training (and saving) it under the data directory when there is none."""
    from core.change import load_or_train_segmenter

    segmenter = load_or_train_segmenter(context.lab.data_dir, progress=context.progress)
    parameters = sum(parameter.numel() for parameter in segmenter.parameters())
    return jsonable({"parameters": parameters, "data_dir": context.lab.data_dir})


def check_segmenter_params(params: dict[str, Any], settings: Settings) -> None:
    if params:
        raise ValueError(f"a segmenter job takes no parameters, got {sorted(params)}")


SEGMENTER = JobKind(
    name="segmenter",
    function=run_segmenter,
    description="train the robot segmenter m_phi (or load the saved one)",
    check_params=check_segmenter_params,
)
