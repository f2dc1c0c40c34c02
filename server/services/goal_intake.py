"""Adding goals: an operator's uploaded image (checked, decoded, resized) or one captured with the scripted expert."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

import numpy as np
from sqlalchemy.orm import Session

from core.catalog import catalog
from server.errors import TooLarge, Unprocessable
from server.services.goals import array_bytes, decode_goal_upload, encode_png
from storage import crud
from storage.models import Goal

if TYPE_CHECKING:
    from server.lab import Lab


def check_target(kitchen: str, target: str) -> None:
    """Unprocessable unless ``target`` is one of ``kitchen``'s objects."""
    targets = catalog().targets[kitchen]
    if target not in targets:
        raise Unprocessable(f"target {target!r} is not in {kitchen}; choose one of {', '.join(targets)}")


def store_upload(lab: Lab, kitchen: str, target: str, data: bytes, content_type: str | None, name: str,
                 operator: str | None = None) -> Goal:
    """Store an uploaded goal image after the lab's checks: TooLarge over the byte or pixel cap,
    UnsupportedMedia for a type the lab does not read, Unprocessable for a corrupt image or a wrong target."""
    check_target(kitchen, target)
    settings = lab.settings
    if len(data) > settings.max_upload_bytes:
        raise TooLarge(f"the upload is over the limit of {settings.max_upload_bytes} bytes")
    image = decode_goal_upload(data, content_type, settings.max_upload_pixels, settings.policy_image_size)
    return _store(lab, kitchen, target, "uploaded", image, name, operator)


def store_capture(lab: Lab, kitchen: str, target: str, seed: int = 0, name: str = "", operator: str | None = None) -> Goal:
    """Reset the kitchen, let the scripted expert reach the target's goal state, store that frame with
    the object and simulator state; Unprocessable when the expert does not get there."""
    with lab.sessions() as session:
        return capture(session, kitchen, target, lab.settings.policy_image_size, seed, name, operator)


def _store(lab: Lab, kitchen: str, target: str, source: Literal["uploaded", "captured"], image: np.ndarray, name: str,
           operator: str | None) -> Goal:
    with lab.sessions() as session:
        return crud.create_goal(session, kitchen=kitchen, target=target, source=source, image_png=encode_png(image),
                                name=name, operator=operator)


def capture(session: Session, kitchen: str, target: str, size: int, seed: int = 0, name: str = "",
            operator: str | None = None) -> Goal:
    """``store_capture`` at ``size`` x ``size`` into ``session``: how ``alan reach --goal capture`` and a
    reproduction capture a goal at their run's image size."""
    from core.goals import capture_goal

    check_target(kitchen, target)
    try:
        captured = capture_goal(kitchen, target, image_size=size, seed=seed)
    except RuntimeError as error:
        raise Unprocessable(str(error)) from error
    goal = captured.goal
    object_state = [float(value) for value in np.asarray(goal.object_state).ravel()]
    return crud.create_goal(session, kitchen=kitchen, target=target, source="captured", image_png=encode_png(goal.image),
                            name=name or goal.name, object_state=object_state, sim_state=array_bytes(captured.sim_state),
                            operator=operator)


def store_image(session: Session, data: bytes, kitchen: str, target: str, size: int, name: str = "") -> Goal:
    """An image file named on the command line stored as an uploaded goal, resized to ``size``
    (``core.goals.decode_goal_image``: Unprocessable with the reason when it is not usable)."""
    from core.goals import decode_goal_image

    try:
        image = decode_goal_image(data, size)
    except ValueError as error:
        raise Unprocessable(str(error)) from error
    return crud.create_goal(session, kitchen=kitchen, target=target, source="uploaded", image_png=encode_png(image),
                            name=name)
