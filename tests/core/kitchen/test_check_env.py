"""Every one of the six settings passes Gymnasium's environment checker without a warning."""

from __future__ import annotations

import pytest

from core.kitchen.check import run_env_checker

from .conftest import SETTINGS


@pytest.mark.parametrize("kitchen, target", SETTINGS)
def test_gymnasium_check_env(kitchen_envs, kitchen, target):
    passed, messages = run_env_checker(kitchen_envs(kitchen, target))
    assert passed, messages


def test_an_unclosed_object_finalised_during_the_check_is_not_the_envs_warning(kitchen_envs, monkeypatch):
    """CI once failed the pot's check on a psycopg connection that another test dropped and the garbage collector
    finalised mid-check. The check keeps its own warnings and leaves such ResourceWarnings out."""
    import warnings

    import gymnasium.utils.env_checker as env_checker

    class Unclosed:
        def __del__(self):
            warnings.warn(f"{self!r} was deleted while still open", ResourceWarning, stacklevel=1)

    def check_env(env):
        Unclosed()  # dropped at once: finalised inside the check, as the garbage collector would
        warnings.warn("the observation is not within the observation space", UserWarning, stacklevel=1)

    monkeypatch.setattr(env_checker, "check_env", check_env)
    passed, messages = run_env_checker(kitchen_envs("kitchen1", "cabinet"))
    assert not passed and messages == ["the observation is not within the observation space"]
