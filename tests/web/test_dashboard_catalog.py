"""The dashboard's selects in a real Chromium list what ``GET /api/catalog`` serves: core's catalogue."""

from __future__ import annotations

import pytest

from benchmarks.live import LiveServer
from core.catalog import catalog
from tests.web.live import chromium

pytestmark = pytest.mark.browser

OPTIONS = "(select) => [...select.options].map((option) => [option.value, option.textContent, option.title])"


def test_the_dashboards_selects_show_the_catalogue(tmp_path):
    offered = catalog()
    with LiveServer(tmp_path / "data", viser=False) as lab, chromium() as browser:
        page = browser.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.goto(lab.url + "/")
        page.fill("#signin-token", lab.token)
        page.click("#signin-submit")
        page.wait_for_selector("#run-methods input")

        for tab, kitchen_select, target_select in (("runs", "#run-kitchen", "#run-target"),
                                                   ("goals", "#goal-kitchen", "#goal-target")):
            page.click(f"nav a[data-page={tab}]")
            kitchens = page.eval_on_selector(kitchen_select, OPTIONS)
            assert [value for value, _text, _title in kitchens] == list(offered.kitchen_names), kitchen_select
            for kitchen, targets in offered.targets.items():
                page.select_option(kitchen_select, kitchen)
                shown = page.eval_on_selector(target_select, OPTIONS)
                assert [(value, text) for value, text, _title in shown] == [(t, t) for t in targets], kitchen

        page.click("nav a[data-page=runs]")
        methods = page.eval_on_selector_all(
            "#run-methods label", "(labels) => labels.map((label) => [label.querySelector('input').value, "
            "label.textContent.trim(), label.title, label.querySelector('input').checked])")
        assert methods == [[m.name, m.name, m.description, m.name == "alan"] for m in offered.methods]
        presets = page.eval_on_selector("#run-preset", OPTIONS)
        assert presets == [[p.name, p.name, p.description] for p in offered.presets]
        assert page.eval_on_selector("#run-preset", "(select) => select.value") == offered.preset_names[0] == "smoke"
        assert errors == []
