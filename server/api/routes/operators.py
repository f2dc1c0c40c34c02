"""``/api/operators/me``: who the presented token belongs to."""

from __future__ import annotations

from fastapi import APIRouter

from server.deps import OperatorDep
from server.schemas import OperatorPublic

router = APIRouter(prefix="/operators", tags=["operators"])


@router.get("/me", response_model=OperatorPublic)
def me(operator: OperatorDep) -> OperatorPublic:
    return OperatorPublic.model_validate(operator)
