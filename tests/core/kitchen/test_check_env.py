"""Every one of the six settings passes Gymnasium's environment checker without a warning."""

from __future__ import annotations

import pytest

from core.kitchen.check import run_env_checker

from .conftest import SETTINGS


@pytest.mark.parametrize("kitchen, target", SETTINGS)
def test_gymnasium_check_env(kitchen_envs, kitchen, target):
    passed, messages = run_env_checker(kitchen_envs(kitchen, target))
    assert passed, messages
