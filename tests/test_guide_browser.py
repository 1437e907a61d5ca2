"""The guide end to end in a real browser: headless Chromium through Playwright.

Playwright drives Debian's or Ubuntu's Chromium (``apt install chromium``), or one Playwright
installed itself (``playwright install chromium``); ``MM_PHRI_CHROMIUM`` names another binary.
"""

import json
import os
import shutil

import gymnasium as gym
import numpy as np
import pytest
from test_guide import Running  # tests/ is on the path (pytest puts a test file's folder there)

import mm_phri_env  # noqa: F401  (registers the envs)
from mm_phri_env.guide.recording import episode_metadata, replay
from mm_phri_env.guide.server import GuideServer
from mm_phri_env.guide.session import Session

sync_api = pytest.importorskip("playwright.sync_api")
minari = pytest.importorskip("minari")

PLANAR = "mm_phri_env/PlanarMM-v0"


def _chromium():
    named = os.environ.get("MM_PHRI_CHROMIUM")
    if named:
        return named
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def browser():
    with sync_api.sync_playwright() as p:
        try:
            b = p.chromium.launch(headless=True, executable_path=_chromium())
        except Exception as err:
            pytest.skip(f"no Chromium for Playwright here ({str(err).splitlines()[0]}); "
                        f"apt install chromium, or playwright install chromium")
        yield b
        b.close()


def _to_page(page, x, y):
    """The page position of world point (x, y) in the top view (the page's own helper)."""
    u, v = page.evaluate(f"guide.toPage({x}, {y})")
    return u, v


def _wait(page, predicate, timeout=60.0):
    page.wait_for_function(predicate, timeout=timeout * 1e3)


def test_the_page_loads_and_a_drag_moves_the_end_effector_by_the_spring(browser):
    server = GuideServer(free=(PLANAR, {"resolver": "pg-exp1", "task": "paper-rectangle"}), port=0)
    with Running(server):
        page = browser.new_page(viewport={"width": 1200, "height": 800})
        page.goto(f"http://127.0.0.1:{server.port}/")
        _wait(page, "document.getElementById('start') && !document.getElementById('start').hidden")
        page.click("#start")
        _wait(page, "state !== null && state.ee !== undefined && box !== null")
        x0, y0 = server.info["ee_pose"][:2]
        page.mouse.move(*_to_page(page, x0, y0))
        page.mouse.down()
        page.mouse.move(*_to_page(page, x0 + 0.1, y0), steps=5)
        page.wait_for_timeout(3000)  # C/K = 0.4 s: the handle sits at the cursor after 3 s
        target = np.array(server.cursor)
        ee = np.array(server.info["ee_pose"][:2])
        page.mouse.up()
        shown = page.evaluate("state.ee")
        page.close()
    # the cursor is where the page put it (to a pixel: the view is about 1 mm a pixel)
    np.testing.assert_allclose(target, [x0 + 0.1, y0], atol=3e-3)
    np.testing.assert_allclose(ee, target, atol=2e-3)
    np.testing.assert_allclose(shown, ee, atol=2e-3)


def test_a_session_of_two_conditions_runs_through_the_page_and_is_recorded(browser, tmp_path):
    session = Session.from_mapping({"resolvers": ["mpp", "pg-exp1"], "tasks": ["random-reach"],
                                    "practice": 0, "trials": 1, "rest_seconds": 0, "seed": 3})
    server = GuideServer(session, "P02", tmp_path, port=0)
    with Running(server):
        page = browser.new_page(viewport={"width": 1200, "height": 800})
        page.goto(f"http://127.0.0.1:{server.port}/")
        for done in (1, 2):
            _wait(page, "!document.getElementById('start').hidden")
            page.click("#start")
            _wait(page, "state !== null && state.phase === 'trial' && box !== null")
            env = server.env.unwrapped
            ref = env.task.reference.pose[:, :2].copy()
            page.mouse.move(*_to_page(page, *server.info["ee_pose"][:2]))
            page.mouse.down()
            # the scripted person: the cursor a third of a second ahead on the intended path
            while server.phase == "trial":
                k = min(int(server.info["step"]) + 33, len(ref) - 1)
                page.mouse.move(*_to_page(page, *ref[k]))
                page.wait_for_timeout(20)
            page.mouse.up()
            _wait(page, "!document.getElementById('tlx').hidden")
            for name, value in (("mental", 40), ("physical", 25), ("temporal", 30),
                                ("performance", 10), ("effort", 35), ("frustration", 5)):
                page.evaluate(f"document.getElementById('tlx-{name}').value = {value}")
            page.click("#submit")
            assert len(server.finished) == done
        _wait(page, "state !== null && state.phase === 'done'")
        page.close()
    assert all(r["success"] for r in server.finished), server.finished
    ds = minari.load_dataset("mm-phri/P02-v0")
    assert ds.total_episodes == 2
    order = [c.name for c in session.order("P02")]
    for i in range(2):
        meta = episode_metadata(ds, i)
        assert meta["participant"] == "P02" and meta["condition"] == order[i]
        worst = replay(ds, i, lambda m: gym.make(m["env_id"], resolver=m["resolver"],
                                                 task=m["task"], **m["env_kwargs"]))
        assert worst["observations"] == worst["q"] == worst["q_velocity"] == 0.0
    answers = json.loads((tmp_path / "P02_questionnaire.json").read_text())
    assert set(answers) == set(order) and answers[order[0]]["physical"] == 25
    timing = [r["timing"]["on_time"] for r in server.finished]
    assert min(timing) >= 0.95, server.finished
