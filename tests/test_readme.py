"""Every code block of README.md runs as written, and the report it produces works in a browser.

* ```python blocks run in a fresh interpreter each, in document order, in one scratch folder;
* ```bash blocks: each ``tvsmc ...`` line runs in that folder through :func:`tvsmc.cli.main`
  (the function the ``tvsmc`` console script calls; ``tvsmc --version`` also goes through the
  installed script), any other line through ``bash -c``; each must exit 0, or with the status
  its comment states (``# ... exit status 1 ...``). The two install one-liners (``python3 -m venv ... && pip
  install ...``) are skipped: they build a second virtual environment and install from the
  index, which is what CI itself does (``.ci/run``) before it runs this test;
* the plain block with the one-line error is what ``tvsmc simulate`` prints for that file;
* ``results/report.html`` as the README's ``tvsmc reproduce all --out results`` left it is opened in
  Debian's Chromium through Playwright: every figure decodes, no request leaves the file, the
  claims table lists every claim with PASS.

The tests share one run of the README (about 20 s on 2 cores, most of it drawing the figures),
grouped onto one xdist worker.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
CHROMIUM = "/usr/bin/chromium"
BUDGET_S = 300  # per README block: far above the ~20 s of the whole README on 2 cores

pytestmark = pytest.mark.xdist_group("readme")


def blocks(text: str) -> list[tuple[str, str]]:
    """(language, body) of every fenced block, in order."""
    return [(m[1], m[2]) for m in re.finditer(r"^```(\w*)\n(.*?)^```", text, flags=re.S | re.M)]


def _is_install(line: str) -> bool:
    return "pip install" in line


def _run_tvsmc(argv: list[str], cwd: Path) -> tuple[int, str, str]:
    from tvsmc.cli import main

    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = main(argv)
            except SystemExit as exc:  # --version, --help
                rc = exc.code
    finally:
        os.chdir(old)
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def readme_run(tmp_path_factory):
    """Run every block in order; return the scratch folder and a log of what ran."""
    work = tmp_path_factory.mktemp("readme")
    log = []
    for lang, body in blocks(README.read_text(encoding="utf-8")):
        if lang == "python":
            proc = subprocess.run([sys.executable, "-c", body], cwd=work, capture_output=True, text=True,
                                  timeout=BUDGET_S)
            log.append(("python", body, proc.returncode, proc.stderr))
        elif lang == "bash":
            for line in body.splitlines():
                cmd = line.split(" #")[0].strip()
                if not cmd:
                    continue
                if _is_install(cmd):
                    log.append(("skip", cmd, 0, "install one-liner: CI runs it in .ci/run"))
                    continue
                argv = shlex.split(cmd)
                if argv[0] == "tvsmc":
                    rc, out, err = _run_tvsmc(argv[1:], work)
                else:  # e.g. `make -C ctrl && ctrl/example_main`: through bash, as a reader types it
                    proc = subprocess.run(["bash", "-c", cmd], cwd=work, capture_output=True, text=True,
                                          timeout=BUDGET_S)
                    rc, err = proc.returncode, proc.stderr
                # a line may state its exit status in its comment ("# ... exit status 1 ..."): it must
                # be that one; every other line must exit 0
                said = re.search(r"#.*\bexit status (\d+)", line)
                expected = int(said[1]) if said else 0
                log.append(("bash", cmd, 0 if rc == expected else (rc if rc != 0 else -1), err))
                if cmd == "tvsmc reproduce all --out results":  # the later `simulate` replaces this report
                    shutil.copy(work / "results" / "report.html", work / "paper_report.html")
    return work, log


def _fences(text: str) -> list[tuple[str, str]]:
    """(language, body) of every fenced block by a line scan: a second reading of the README,
    independent of the regular expression of :func:`blocks` that the run uses."""
    out, lang, body = [], None, []
    for line in text.splitlines(keepends=True):
        if line.startswith("```"):
            if lang is None:
                lang, body = line[3:].strip(), []
            else:
                out.append((lang, "".join(body)))
                lang = None
        elif lang is not None:
            body.append(line)
    assert lang is None, "README.md has an unclosed code block"
    return out


def test_the_blocks_that_ran_are_the_readme_s(readme_run):
    """What the run executed is the README's blocks, by content and in order: every python block's
    whole text and every line of every bash block (the two install one-liners logged as skipped).
    The blocks it does not run are the error example (test below) and the ``console`` block,
    which shows placeholders and the sweep extra's commands."""
    _, log = readme_run
    fences = _fences(README.read_text(encoding="utf-8"))
    assert [what for kind, what, *_ in log if kind == "python"] == [b for lang, b in fences if lang == "python"]
    lines = [ln.split(" #")[0].strip() for lang, b in fences if lang == "bash" for ln in b.splitlines()]
    assert [what for kind, what, *_ in log if kind in ("bash", "skip")] == [ln for ln in lines if ln]
    # blocks in another shell or Python dialect would not run: only the console block is one
    not_run = [lang for lang, b in fences if lang in ("", "sh", "shell", "console", "py", "python3", "pycon")
               and not b.startswith("tvsmc: error:")]
    assert not_run == ["console"]


def test_claims_block_prints_the_scenario_s_claims(readme_run):
    """The block that runs my.toml (the built-in step scenario, written by ``tvsmc scenarios
    --write step my.toml``) prints PASS and the text of each claim of that scenario, in order."""
    from tvsmc import scenarios

    work, _ = readme_run
    (body,) = [b for lang, b in _fences(README.read_text(encoding="utf-8")) if lang == "python" and "claims" in b]
    proc = subprocess.run([sys.executable, "-c", body], cwd=work, capture_output=True, text=True, timeout=BUDGET_S)
    assert proc.returncode == 0, proc.stderr[-2000:]
    claims = scenarios.load("step").claims
    assert claims and proc.stdout.splitlines() == [f"PASS {c.text}" for c in claims]


def test_every_block_runs(readme_run):
    _, log = readme_run
    failed = [(kind, what, rc, err[-500:]) for kind, what, rc, err in log if rc != 0]
    assert not failed
    ran = [what for kind, what, _, _ in log if kind == "bash"]
    assert "tvsmc reproduce all --out results" in ran and "tvsmc simulate my.toml --out my-results" in ran
    assert sum(kind == "skip" for kind, *_ in log) == 2  # exactly the two install one-liners


def test_forcing_block_does_what_its_comments_say():
    """The TimeVaryingForcing block, run as written, then its comments checked in the same
    interpreter: e = 0 for t > tf (and |e(tf)| <= 1e-12), e(0) = e0 and f(0) = de0 + c e0 (the
    paper's (C1)); fn.alpha is the alpha of e(tf) = 0, here found by numerical quadrature of
    e(tf) = e0 exp(-c tf) + int_0^tf exp(-c (tf - t)) f(t) dt with f of (10), affine in alpha."""
    (body,) = [b for lang, b in _fences(README.read_text(encoding="utf-8"))
               if lang == "python" and "TimeVaryingForcing(" in b]
    check = textwrap.dedent("""
        import math
        from scipy.integrate import quad
        c, e0, de0, tf, tn = fn.c, fn.e0, fn.de0, fn.tf, fn.tn
        assert np.all(e[t > tf] == 0.0) and abs(e[t == tf]).max() <= 1e-12, e[t >= tf][:3]
        assert e[0] == e0 and abs(f[0] - (de0 + c * e0)) <= 1e-12
        k, W = de0 + c * e0, math.pi / (tf - tn)
        f0 = lambda s: k if s <= tn else k * (1 + math.cos(W * (s - tn))) / 2
        f1 = lambda s: -math.sin(math.pi * s / (2 * tn)) if s <= tn else -(1 + math.cos(W * (s - tn))) / 2
        opts = dict(points=[tn], epsabs=0.0, epsrel=1e-13, limit=200)
        i0 = quad(lambda s: math.exp(-c * (tf - s)) * f0(s), 0.0, tf, **opts)[0]
        i1 = quad(lambda s: math.exp(-c * (tf - s)) * f1(s), 0.0, tf, **opts)[0]
        alpha = -(e0 * math.exp(-c * tf) + i0) / i1
        assert abs(fn.alpha - alpha) <= 1e-9 * abs(alpha), (fn.alpha, alpha)
        print("checked")
    """)
    proc = subprocess.run([sys.executable, "-c", body + check], capture_output=True, text=True, timeout=BUDGET_S)
    assert proc.returncode == 0 and proc.stdout.splitlines() == ["checked"], proc.stderr[-2000:]


def test_readme_outputs_exist(readme_run):
    work, _ = readme_run
    from figure_checks import check_png

    # tvsmc design ... --tn 0.2 0.4 0.6 --plot fig1.png: a real figure with its three curves drawn
    check_png(work / "fig1.png", colours=("C0", "C1", "C2"))
    assert (work / "my.toml").exists()
    # simulate my.toml wrote my-results/my (renamed after its file); the paper's report in results/ is
    # still the paper's (issue 18: the README's sequence used to replace it)
    assert json.loads((work / "my-results" / "my" / "metrics.json").read_text())["name"] == "my"
    assert json.loads((work / "my-results" / "summary.json").read_text())["scenarios"][0]["name"] == "my"
    assert [s["name"] for s in json.loads((work / "results" / "summary.json").read_text())["scenarios"]][:2] == \
        ["fig1", "step"]


def test_console_script_version():
    exe = shutil.which("tvsmc", path=os.path.dirname(sys.executable)) or shutil.which("tvsmc")
    if exe is None:
        pytest.skip("the tvsmc console script is not installed in this environment (pip install -e .)")
    from importlib.metadata import version

    proc = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=BUDGET_S)
    assert proc.returncode == 0 and proc.stdout.strip() == f"tvsmc {version('tvsmc')}"


def test_error_example_is_what_the_cli_prints(tmp_path):
    text = README.read_text(encoding="utf-8")
    (example,) = [body.strip() for lang, body in blocks(text) if lang == "" and body.startswith("tvsmc: error:")]
    from tvsmc import scenarios

    bad = scenarios.text("step").replace("tf = 0.8", "tf = -0.8")
    (tmp_path / "my.toml").write_text(bad)
    rc, out, err = _run_tvsmc(["simulate", "my.toml", "--out", "results"], tmp_path)
    assert rc == 2 and err.strip() == example


# ---------------------------------------------------------------- the report in a real browser
BROWSER_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--no-first-run", "--disable-sync"]


@pytest.fixture(scope="module")
def page_of_report(readme_run):
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is absent (Debian package chromium; .ci/run installs it)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is in the test extra")
    report = readme_run[0] / "paper_report.html"  # results/report.html as `tvsmc reproduce all` left it
    with sync_api.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=BROWSER_ARGS)
        try:
            page = browser.new_page()
            requests = []
            page.on("request", lambda r: requests.append(r.url))
            page.goto(report.as_uri())
            page.wait_for_load_state("load")
            images = page.evaluate("""async () => Promise.all(Array.from(document.images).map(async im => {
                let ok = true; try { await im.decode(); } catch (e) { ok = false; }
                return {alt: im.alt, ok: ok, w: im.naturalWidth, h: im.naturalHeight, src: im.src.slice(0, 22)};
            }))""")
            rows = page.evaluate("""() => Array.from(document.querySelectorAll('#claims tr')).slice(1)
                .map(tr => Array.from(tr.cells).map(td => td.innerText))""")
            title = page.title()
            h1 = page.locator("h1").inner_text()
        finally:
            browser.close()
    return {"requests": requests, "images": images, "rows": rows, "title": title, "h1": h1, "report": report}


def test_report_figures_decode_in_the_browser(page_of_report):
    from tvsmc import scenarios

    imgs = page_of_report["images"]
    assert [im["alt"] for im in imgs] == scenarios.names()
    for im in imgs:
        assert im["ok"] and im["w"] > 500 and im["h"] > 500 and im["src"] == "data:image/png;base64,", im


def test_report_makes_no_external_request(page_of_report):
    reqs = [u for u in page_of_report["requests"] if not u.startswith("data:")]
    assert reqs == [page_of_report["report"].as_uri()]


def test_report_claims_table_in_the_browser(page_of_report):
    from tvsmc import scenarios

    rows = page_of_report["rows"]
    n_claims = sum(len(scenarios.load(n).claims) for n in scenarios.names())
    assert len(rows) == n_claims
    assert {r[0] for r in rows} == set(scenarios.names()) and all(r[2] == "PASS" for r in rows)
    assert page_of_report["h1"] == "tvsmc: the paper's experiments in simulation"
