"""MLflow's UI in a real browser (Debian's chromium driven by Playwright) on a 3-job sweep's store.

The sweep runs through the real ``gaitexp -m`` CLI into a temporary store; ``mlflow ui``
serves it on a free loopback port; headless chromium (no network: every request that is
not to 127.0.0.1 is aborted) opens the link the sweep printed (the "Model training" runs
table) and the parent run's page, then a child's artifact view. Screenshots land in
``outputs/ui-screenshots/``. Skipped only when chromium or Playwright is not installed.

The side bar of a run opened from MLflow's runs table is the browser's choice, not the
experiment's (MLflow 3.18: the URL's ``workflowType``, which the table's run links drop, else
the choice last made in that browser, GenAI until then; no experiment tag is read for it). The
test measures it in a fresh profile, checks the remedy for users (pick "Model training"
once in that side bar: later runs keep it), and reports the fresh-profile view as an expected
failure while MLflow behaves so; it passes outright once MLflow keeps the view.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from .conftest import PROJECT, run_cli
from .test_mlflow_ui import free_port

MLFLOW = Path(sys.executable).parent / "mlflow"
CHROMIUM = next((p for p in ("/usr/bin/chromium", shutil.which("chromium") or "") if p and Path(p).is_file()), None)
SHOTS = PROJECT / "outputs" / "ui-screenshots"
ESTIMATORS = ["piecewise_sigmoid", "atan2_int", "atan2_dot"]
SMALL = ["dataset.n_subjects=2", "dataset.strides_per_mode=5", "dataset.modes=[LW,RA]", "figures.n_cycles=3"]
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]  # fmt: skip
UI_WAIT_MS = 240_000  # the UI's bundles take a while on a loaded 2-core machine


def _sync_playwright():
    if CHROMIUM is None:
        pytest.skip("chromium not found (/usr/bin/chromium; Debian: apt-get install chromium)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("playwright for Python not installed (pip install playwright; the test extra has it)")
    return sync_playwright


def _wait_healthy(base: str, server: subprocess.Popen, timeout_s: float = 240) -> None:
    deadline = time.time() + timeout_s
    while True:
        try:
            with urllib.request.urlopen(base + "/health", timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            if server.poll() is not None or time.time() > deadline:
                out = server.stdout.read() if server.poll() is not None else ""
                pytest.fail(f"mlflow ui did not start: {out[-2000:]}")
            time.sleep(0.5)


def _close_assistant(page) -> None:
    """MLflow 3's assistant side panel covers a third of the page: close it when it is there."""
    try:
        page.get_by_role("button", name="Close", exact=True).first.click(timeout=3000)
    except Exception:  # no assistant panel in this MLflow version
        pass


def _open_child_from_table(page, name: str) -> None:
    """Click a run's name in the runs table and wait for its run page."""
    page.get_by_role("link", name=name, exact=True).first.click()
    page.get_by_text("Overview").first.wait_for()
    page.get_by_text(name, exact=True).first.wait_for()
    time.sleep(1.0)  # the side bar settles after the run's data


@pytest.mark.slow
def test_sweep_reads_like_a_results_table_in_the_browser(tmp_path: Path):
    sync_playwright = _sync_playwright()
    store_dir = tmp_path / "store"
    proc = run_cli(
        ["-m", f"estimator={','.join(ESTIMATORS)}", *SMALL, f"tracking.uri=sqlite:///{store_dir / 'mlflow.db'}",
         f"hydra.sweep.dir={tmp_path / 'sweep'}"],
        cwd=tmp_path, timeout=900,
    )  # fmt: skip
    link = re.search(r"mlflow ui: (http://\S+)", proc.stdout)
    assert link, proc.stdout[-2000:]
    assert (store_dir / "mlartifacts").is_dir()  # artifacts beside the store, not under the working dir
    assert not (tmp_path / "outputs" / "mlartifacts").exists()
    parent_id = (tmp_path / "sweep" / "mlflow_parent_run.txt").read_text().strip()

    port = free_port()
    cmd = [str(MLFLOW), "ui", "--backend-store-uri", f"sqlite:///{store_dir / 'mlflow.db'}", "--host", "127.0.0.1",
           "--port", str(port), "--workers", "1"]  # fmt: skip  (4 workers keep dying on a loaded 2-core box)
    server = subprocess.Popen(cmd, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    base = f"http://127.0.0.1:{port}"
    runs_url = link.group(1).replace("http://127.0.0.1:5000", base)
    SHOTS.mkdir(parents=True, exist_ok=True)
    blocked: list[str] = []
    try:
        _wait_healthy(base, server)
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                str(tmp_path / "chromium-profile"), executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True,
                viewport={"width": 1500, "height": 950},
            )  # fmt: skip

            def only_loopback(route):
                url = route.request.url
                if url.startswith((base, "data:", "blob:")):
                    route.continue_()
                else:
                    blocked.append(url)
                    route.abort()

            ctx.route("**/*", only_loopback)
            page = ctx.new_page()
            page.set_default_timeout(UI_WAIT_MS)

            # 1. the runs table the sweep's link opens: three distinct child names, best first
            page.goto(runs_url, wait_until="domcontentloaded")
            for name in ESTIMATORS:
                page.get_by_role("link", name=name, exact=True).first.wait_for()
            _close_assistant(page)
            page.get_by_text("s_tilde.rmse.all").first.wait_for()
            try:
                page.get_by_role("button", name="Hide banner").first.click(timeout=3000)  # "viewing a shared view"
            except Exception:
                pass
            time.sleep(1.0)
            page.screenshot(path=str(SHOTS / "mlflow_runs_table.png"))
            body = page.inner_text("body")
            assert "Judges" not in body  # the "Model training" side bar, not the GenAI one
            positions = [body.find(n + "\n") for n in ESTIMATORS]
            assert all(p >= 0 for p in positions), body[:3000]
            assert "estimator=" not in body and "tracking.uri" not in body  # names are values, not override strings

            # 1b. a child opened from that table in this fresh profile: its run page's side bar
            _open_child_from_table(page, ESTIMATORS[0])
            page.screenshot(path=str(SHOTS / "mlflow_child_from_table.png"))
            child_view_genai = "Judges" in page.inner_text("body")
            if child_view_genai:  # the remedy: pick "Model training" once there; the browser keeps it
                page.get_by_role("button", name="Model training", exact=True).first.click()
                page.get_by_text("s_tilde.rmse.all").first.wait_for()  # the toggle returns to the runs table
            # 1c. from the printed link again, another child: the "Model training" side bar now
            page.goto(runs_url, wait_until="domcontentloaded")
            _open_child_from_table(page, ESTIMATORS[1])
            body = page.inner_text("body")
            assert "Judges" not in body and "Model registry" in body, body[:2000]

            # 2. the parent run's page: its description is the results table, one row per child
            page.goto(f"{base}/#/experiments/{runs_url.split('/experiments/')[1].split('/')[0]}/runs/{parent_id}"
                      "?workflowType=machine_learning", wait_until="domcontentloaded")  # fmt: skip
            page.get_by_text("Best:").first.wait_for()
            _close_assistant(page)
            more = page.get_by_text("Show more")
            if more.count():
                more.first.click()
            table = page.locator("table").filter(has_text="s̃ RMSE all").first
            table.wait_for()
            rows = table.locator("tbody tr")
            assert rows.count() == 3
            texts = [rows.nth(i).inner_text() for i in range(3)]
            assert sorted(next(n for n in ESTIMATORS if n in t.split("\t")[1]) for t in texts) == sorted(ESTIMATORS)
            pooled = [float(t.split("\t")[2]) for t in texts]
            assert pooled == sorted(pooled) and all(0 < v < 50 for v in pooled)  # numbers, best first
            table.scroll_into_view_if_needed()
            page.screenshot(path=str(SHOTS / "mlflow_sweep_parent.png"), full_page=False)

            # 3. the best child's link (it opens a new tab) leads to its run; its artifact view renders the figure
            best = texts[0].split("\t")[1].strip()
            href = table.locator("a", has_text=best).first.get_attribute("href")
            assert href and href.startswith("#/experiments/") and "workflowType=machine_learning" in href
            page.goto(f"{base}/{href}", wait_until="domcontentloaded")
            page.get_by_text(best, exact=True).first.wait_for()
            page.get_by_role("tab", name="Artifacts").first.click()
            page.get_by_text("phase_vs_truth.png").first.click()
            page.wait_for_function("() => [...document.images].some(i => i.complete && i.naturalWidth > 300)")
            _close_assistant(page)
            page.screenshot(path=str(SHOTS / "mlflow_child_figure.png"))
            ctx.close()
    finally:
        server.terminate()
        try:
            server.wait(timeout=20)
        except subprocess.TimeoutExpired:
            server.kill()
    if child_view_genai:  # everything else held, the remedy too; this one is MLflow's (no tag or setting decides it)
        import mlflow

        pytest.xfail(f"MLflow {mlflow.__version__}: a run opened from the runs table in a fresh browser shows the "
                     "GenAI side bar (its links drop workflowType=machine_learning; the view falls back to the "
                     "browser's last choice) until the user picks 'Model training' once")
