"""Zero-shot goal reaching (paper §Achieving goals): goal features phi, kNN retrieval, CEM refinement.

The entry point the server's reach job and ``alan reach`` call::

    from core.goals import ReachConfig, load_run_context, run_reach

    run = load_run_context(run_id, store, data_dir=data_dir)  # store: any core.types.ReplaySource
    summary = run_reach(
        goal,                    # GoalSpec(image (H, W, 3) uint8, kitchen, target, source, object_state, goal_id)
        run,                     # RunContext: the run's world model, f_c, kitchen factory, exploration data
        sink,                    # TrialSink: record(goal, run, result: TrialResult) -> trajectory id
        config=ReachConfig(),    # top_trajectories=2, executions=5, features="change", cem=None, init_std, seed
        progress=callback,       # core.types.ProgressCallback: "features", "retrieved", "trial", "finished"
        should_stop=lambda: stop_requested,  # raises core.types.Cancelled at the next safe point
    ) -> dict                    # goal_id, run_id, method, target, features, trials, matches,
                                 # oracle_successes, success_rate (None for uploaded goals), events

``server.services.reach.StoreTrialSink(engine)`` is the storage-backed sink (each trial a phase "goal"
trajectory in a companion run of the source run, plus its GoalTrial row); ``goal_spec_from_row``
turns a stored Goal into a GoalSpec. Goals: ``decode_goal_image`` validates uploads,
``capture_goal`` captures them from the simulator. Results: ``success_table`` / ``format_table``.
"""

from core.goals.capture import Capture, capture_goal
from core.goals.extractor import ExtractorContext, FeatureExtractor
from core.goals.features import (
    PixelFeatures,
    WorldModelEmbedding,
    extractor_names,
    make_extractor,
    register_extractor,
)
from core.goals.goal import GoalSpec, decode_goal_image, encode_png
from core.goals.knn import Match, rank_trajectories, retrieve
from core.goals.reach import GoalActor, ReachConfig, RunContext, TrialResult, TrialSink, run_reach
from core.goals.results import Cell, TrialRecord, format_table, success_table
from core.goals.run import load_run_context

__all__ = [
    "Capture",
    "Cell",
    "ExtractorContext",
    "FeatureExtractor",
    "GoalActor",
    "GoalSpec",
    "Match",
    "PixelFeatures",
    "ReachConfig",
    "RunContext",
    "TrialRecord",
    "TrialResult",
    "TrialSink",
    "WorldModelEmbedding",
    "capture_goal",
    "decode_goal_image",
    "encode_png",
    "extractor_names",
    "format_table",
    "load_run_context",
    "make_extractor",
    "rank_trajectories",
    "register_extractor",
    "retrieve",
    "run_reach",
    "success_table",
]
