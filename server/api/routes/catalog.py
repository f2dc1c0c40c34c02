"""``/api/catalog``: the kitchens with their targets, the methods and the presets, from ``core.catalog``."""

from __future__ import annotations

import dataclasses

from fastapi import APIRouter

from core.catalog import catalog as core_catalog
from server.schemas import CatalogPublic

router = APIRouter(tags=["catalog"])


@router.get("/catalog", response_model=CatalogPublic)
def catalog() -> CatalogPublic:
    """What the lab offers, in the order forms list it; public and read-only (the dashboard fills its selects from it)."""
    return CatalogPublic.model_validate(dataclasses.asdict(core_catalog()))
