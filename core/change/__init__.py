"""Environment change: the robot segmenter m_phi and the change metric f_c."""

from core.change.checkpoints import load_or_train_segmenter, load_segmenter
from core.change.metric import ChangeConfig, change_image, change_images, change_overlay_png
from core.change.segmenter import RobotSegmenter, SegmenterConfig

__all__ = [
    "ChangeConfig",
    "RobotSegmenter",
    "SegmenterConfig",
    "change_image",
    "change_images",
    "change_overlay_png",
    "load_or_train_segmenter",
    "load_segmenter",
]
