"""The page in a real browser: Playwright driving Debian's Chromium. Whole games clicked
as X and as O (the agent never loses), a training run started, stepped and run (the
heatmap and the curve change), a route picked, Taxi animated; each page's screenshot
saved (QLEARN_SCREENSHOTS=DIR keeps them there; docs/how-to/serve.md shows
docs/screenshots/)."""

import socket
import threading
import time

import pytest

from browser import CHROMIUM, FLAGS, need_chromium
from browser import screenshot as keep_screenshot

need_chromium()

import uvicorn  # noqa: E402
from playwright.sync_api import sync_playwright  # noqa: E402

import qlearn.agents.registry  # noqa: E402
from qlearn.web.app import create_app  # noqa: E402


@pytest.fixture(scope="module")
def server():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    config = uvicorn.Config(create_app(), host="127.0.0.1", port=port, log_level="warning")
    srv = uvicorn.Server(config)
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    for _ in range(200):
        if srv.started:
            break
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}"
    srv.should_exit = True
    thread.join(timeout=10)


@pytest.fixture(scope="module")
def page(server, tmp_path_factory):
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            str(profile),
            executable_path=CHROMIUM,
            args=FLAGS,
            headless=True,
            viewport={"width": 1300, "height": 900},
        )
        tab = context.new_page()
        tab.goto(server)
        yield tab
        context.close()


def screenshot(page, name, tmp_path):
    path = keep_screenshot(page, name, tmp_path)
    assert path.stat().st_size > 5_000


MARKS = "[...document.querySelectorAll('[data-cell]')].map(b => b.textContent)"


def status(page):
    return page.get_attribute("[data-status]", "data-status")


@pytest.mark.parametrize("side", ["x", "o"])
def test_whole_games_clicked_through_the_page(page, side, tmp_path):
    page.click("[data-tab=play]")
    results = []
    for game in range(6):
        page.click("[data-action=new-game]" if game else f"[data-side={side}]")
        page.wait_for_function(  # a fresh board: empty, or the agent's first X
            f"{MARKS}.filter(m => m !== '').length === {int(side == 'o')} && "
            "document.querySelector('[data-status]').dataset.status === 'your-turn'"
        )
        while status(page) == "your-turn":
            free = page.locator("[data-cell]:enabled")
            n = free.count()
            before = page.evaluate(f"{MARKS}.join('|')")
            free.nth((game * 7 + n * 3) % n).click()
            page.wait_for_function(f"b => {MARKS}.join('|') !== b", arg=before)
        results.append(status(page))
    assert "win" not in results, results  # the person never wins: the agent never loses
    assert set(results) <= {"loss", "draw"}
    marks = page.locator("[data-cell]").all_text_contents()
    assert all(m.rstrip("0123456789.-") in ("", "X", "O") for m in marks)
    screenshot(page, f"play_{side}.png", tmp_path)


EPISODES = "Number(document.querySelector('[data-field=episodes]').textContent)"
PICTURE = "id => document.getElementById(id).toDataURL()"
SET_SPEED = (
    "v => { const s = document.getElementById('speed'); s.value = v; "
    "s.dispatchEvent(new Event('input')); }"
)


@pytest.mark.parametrize("button", ["run", "train-step", "train-episode"])
def test_the_first_click_on_the_learning_tab_answers(page, server, button):
    """A new visitor's first click, with no "New run" before it: Run, One update and
    One episode each make a run of the settings shown and train it."""
    tab = page.context.new_page()
    try:
        tab.goto(server)
        tab.click("[data-tab=learn]")
        tab.wait_for_function("document.querySelector('#problem').options.length > 0")
        blank = tab.evaluate(PICTURE, "heatmap")
        tab.click(f"[data-action={button}]")
        tab.wait_for_function("document.getElementById('learn').dataset.run")
        if button == "train-step":
            tab.wait_for_function("document.getElementById('last-update').textContent !== ''")
        else:
            tab.wait_for_function(f"{EPISODES} >= 1", timeout=60_000)
        assert tab.evaluate(PICTURE, "heatmap") != blank
        assert tab.text_content("#learn-error") == ""
    finally:
        tab.close()


def test_watch_q_learning_learn(page, tmp_path):
    page.click("[data-tab=learn]")
    page.select_option("#problem", "frozenlake")
    page.click("[data-action=start-run]")
    page.wait_for_function("document.getElementById('learn').dataset.run")
    page.wait_for_function(f"{EPISODES} === 0")
    heatmap, curve = page.evaluate(PICTURE, "heatmap"), page.evaluate(PICTURE, "curve")
    page.click("[data-action=train-step]")
    page.wait_for_function("document.getElementById('last-update').textContent !== ''")
    assert page.text_content("#last-update").startswith("last update: s 0, ")
    page.click("[data-action=train-episode]")  # finishes the episode the update began
    page.wait_for_function(f"{EPISODES} === 1")
    page.evaluate(SET_SPEED, 3)  # pieces of 1,000 episodes, 50 of them
    page.click("[data-action=run]")
    page.wait_for_function(f"{EPISODES} === 50001", timeout=60_000)
    assert page.evaluate(PICTURE, "heatmap") != heatmap
    assert page.evaluate(PICTURE, "curve") != curve
    agreement = page.text_content("[data-field=agreement]")
    assert agreement.endswith("%") and float(agreement[:-1]) > 50
    screenshot(page, "learn.png", tmp_path)


def test_watch_dyna_q_plan_with_its_slider(page, tmp_path):
    """Dyna-Q on the Dyna maze: the slider sets the planning steps, and the learned
    model's optimum is drawn beside the true one, certified on the true model."""
    page.click("[data-tab=learn]")
    assert page.is_hidden("#planning-row")
    page.select_option("#problem", "dynamaze")
    page.select_option("#rule", "dyna-q")
    assert page.is_visible("#planning-row")
    page.evaluate(
        "() => { const s = document.getElementById('planning'); s.value = 50; "
        "s.dispatchEvent(new Event('input')); }"
    )
    assert page.text_content("#planning-label") == "50"
    before = page.get_attribute("#learn", "data-run") or ""
    page.click("[data-action=start-run]")
    page.wait_for_function(
        "b => (document.getElementById('learn').dataset.run || '') !== b", arg=before
    )
    assert page.is_visible("#model-planned")
    page.evaluate(SET_SPEED, 1)  # pieces of 10 episodes
    page.click("[data-action=run]")
    page.wait_for_function(f"{EPISODES} >= 30", timeout=60_000)
    page.click("[data-action=stop]")
    page.wait_for_function(
        "document.querySelector('[data-field=model-gap]').textContent === '0.000'"
    )
    screenshot(page, "learn_dyna.png", tmp_path)
    page.select_option("#rule", "q")
    assert page.is_hidden("#planning-row")


def test_a_learner_shows_only_the_options_it_reads_and_sends_them(page):
    """The learner list comes from the registry; the tree backup shows n and its
    target's epsilon (not the planning slider nor lambda), and the run uses them."""
    page.click("[data-tab=learn]")
    offered = page.eval_on_selector_all("#rule option", "os => os.map(o => o.value)")
    assert {"tree-backup", "sarsa-lambda", "prioritized-sweeping"} <= set(offered)
    page.select_option("#problem", "frozenlake")
    page.select_option("#rule", "tree-backup")
    assert page.is_visible("#opt-n") and page.is_visible("#opt-target_epsilon")
    assert page.is_hidden("#planning-row") and page.is_hidden("#opt-lam")
    page.fill("#opt-n", "3")
    before = page.get_attribute("#learn", "data-run") or ""
    page.click("[data-action=start-run]")
    page.wait_for_function(
        "b => (document.getElementById('learn').dataset.run || '') !== b", arg=before
    )
    run = page.evaluate(
        "async () => (await fetch('/api/runs/' + "
        "document.getElementById('learn').dataset.run)).json()"
    )
    assert (run["rule"], run["n"]) == ("tree-backup", 3)
    default = qlearn.agents.registry.learner("tree-backup").config_class().target_epsilon
    assert run["target_epsilon"] == default
    page.select_option("#rule", "sarsa-lambda")
    assert page.is_visible("#opt-lam") and page.is_hidden("#opt-n")


def test_pick_a_route(page, tmp_path):
    page.click("[data-tab=route]")
    page.click("[data-location=L1]")
    page.click("[data-location=L9]")
    page.wait_for_function("document.getElementById('route-text').textContent.includes('->')")
    assert page.text_content("#route-text") == "L1 -> L2 -> L5 -> L8 -> L9"
    assert page.locator("[data-route]").count() == 4
    screenshot(page, "route.png", tmp_path)


def test_taxi_side_by_side(page, tmp_path):
    page.click("[data-tab=taxi]")
    page.fill("#taxi-seed", "2")
    page.click("[data-action=taxi-play]")
    page.wait_for_function(
        "Number(document.querySelector('[data-field=random-steps]').textContent) > "
        "Number(document.querySelector('[data-field=trained-steps]').textContent)",
        timeout=60_000,
    )
    time.sleep(1.5)  # the trained agent's episode is over by now
    assert page.text_content("[data-field=trained-penalties]") == "0"
    screenshot(page, "taxi.png", tmp_path)
