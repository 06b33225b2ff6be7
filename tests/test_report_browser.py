"""The HTML report of the smoke study, opened in a real headless browser (Debian's Chromium).

Snakemake's report is a React app: its pages are built by JavaScript from data embedded in the
file, so the test looks at what the browser rendered, never at the file's text. It opens a copy
of the report with a probe script appended that drives the app through the functions the
report's own links call (``app.showCategory``, ``app.showResultInfo``, ``app.setView``), records
the rendered text of each view and whether each figure's image decodes, and writes that as JSON
into the page; ``chromium --headless --dump-dom`` prints the page after the scripts ran.

Needs ``chromium`` (``apt-get install chromium``): skipped without it on a contributor's machine,
a failure in CI (``CI=true``; ``.ci/run`` installs it). Uses the session's smoke run
(tests/conftest.py ``smoke_report``), so it costs only the browser (a few seconds) when the
end-to-end smoke test runs too.
"""

from __future__ import annotations

import csv
import html
import json
import os
import re
import shutil
import subprocess

import pytest
import yaml

import eelpipe
from eelpipe.figures.registry import REGISTRY

pytestmark = [pytest.mark.workflow, pytest.mark.slow]

#: the probe: after the app has rendered, visit every view and record what it shows
PROBE = r"""
<script id="eelpipe-probe-script">
(function () {
  const wait = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
  const view = () => document.querySelector("#app");
  const tables = (root) => Array.from(root.querySelectorAll("table")).map(
    (t) => Array.from(t.rows).map((r) => Array.from(r.cells).map((c) => c.innerText.trim())));
  async function probe() {
    const out = {categories: {}, images: {}, captions: {}, errors: []};
    for (let i = 0; i < 100 && !(typeof app !== "undefined" && view().innerText.trim()); i++) {
      await wait(100);
    }
    out.landing = view().innerText;
    out.landing_tables = tables(view());
    for (const cat of Object.keys(categories)) {
      app.setView({navbarMode: "menu"});   // back to the menu first, as a reader clicks
      await wait(200);
      app.showCategory(cat);
      await wait(200);
      out.categories[cat] = view().innerText;
    }
    for (const path of Object.keys(results)) {
      const res = results[path];
      if (res.mime_type.startsWith("image/")) {
        app.setView({content: "img", contentPath: res.data_uri, resultPath: path});
        await wait(300);
        const img = Array.from(document.images).find((i) => i.src === res.data_uri);
        out.images[path] = img && img.complete ? [img.naturalWidth, img.naturalHeight] : [0, 0];
      }
      app.showResultInfo(path);
      await wait(200);
      out.captions[path] = {text: view().innerText, tables: tables(view())};
    }
    const pre = document.createElement("pre");
    pre.id = "eelpipe-probe";
    pre.textContent = JSON.stringify(out);
    document.body.appendChild(pre);
  }
  window.addEventListener("error", (e) => console.log("probe saw an error: " + e.message));
  window.addEventListener("load", () => setTimeout(() => probe().catch((e) => {
    const pre = document.createElement("pre");
    pre.id = "eelpipe-probe";
    pre.textContent = JSON.stringify({probe_error: String(e)});
    document.body.appendChild(pre);
  }), 50));
})();
</script>
"""


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        msg = ("chromium is not installed (Debian: apt-get install chromium); the HTML report "
               "is not opened in a browser")
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"{msg}, but CI=true requires it (.ci/run installs it)")
        pytest.skip(msg)
    return exe


def render(exe: str, report, tmp_path) -> dict:
    """The probe's record of the report as Chromium rendered it."""
    page = tmp_path / "report_probe.html"
    text = report.read_text(encoding="utf-8")
    assert text.rstrip().endswith("</html>")
    i = text.rindex("</body>")
    page.write_text(text[:i] + PROBE + text[i:], encoding="utf-8")
    res = subprocess.run(
        [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
         f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=60000",
         "--dump-dom", page.as_uri()],
        capture_output=True, text=True, timeout=300, check=False)
    m = re.search(r'<pre id="eelpipe-probe">(.*?)</pre>', res.stdout, re.DOTALL)
    assert m, f"the probe did not run (exit {res.returncode}):\n{res.stderr[-3000:]}"
    out = json.loads(html.unescape(m.group(1)))
    assert "probe_error" not in out, out
    return out


def _table_with(tables: list, *header: str) -> list[list[str]]:
    found = [t for t in tables if t and all(h in t[0] for h in header)]
    assert found, f"no rendered table with columns {header}: {[t[0] for t in tables if t]}"
    return found[0]


def test_report_shows_figures_tables_and_model_version(tmp_path, request):
    exe = chromium()                                   # skip before building the smoke study
    smoke_report = request.getfixturevalue("smoke_report")
    wf = smoke_report.parent.parent
    out = render(exe, smoke_report, tmp_path)
    config = yaml.safe_load((wf / "config" / "config.yaml").read_text())
    config.update(yaml.safe_load((wf / "config" / "smoke.yaml").read_text()))
    figures = config["figures"]

    # the first page: the model version, the overrides, the two tables
    landing = out["landing"]
    assert f"MODEL_VERSION {eelpipe.MODEL_VERSION}" in landing, landing[:2000]
    assert f"eelpipe {eelpipe.__version__}" in landing
    for name, value in config["sim_overrides"].items():
        assert f"{name} = {value}" in landing
    counts = _table_with(out["landing_tables"], "figure", "ok", "buckled", "not_steady", "other")
    with open(wf / "results" / "tables" / "figure_outcomes.csv", newline="") as fh:
        expected = list(csv.reader(fh))
    assert counts == expected                      # every row and cell, as rendered
    assert [r[0] for r in counts[1:]] == [*figures, "all"]
    claims_shown = _table_with(out["landing_tables"], "id", "verdict", "measured")
    with open(wf / "results" / "tables" / "claims.csv", newline="") as fh:
        expected = list(csv.reader(fh))
    assert claims_shown == expected                # the claims, on the first page
    optimal = _table_with(out["landing_tables"], "freq_Hz", "D", "E_best_speed_Pa",
                          "E_best_efficiency_Pa")
    with open(wf / "results" / "tables" / "optimal_stiffness.csv", newline="") as fh:
        expected = list(csv.reader(fh))
    assert len(optimal) == len(expected) >= 2 and optimal[0] == expected[0]

    # every figure of the config is listed and its image decodes in the browser
    cats = out["categories"]
    assert {"Figures", "Animation", "Tables"} <= set(cats), sorted(cats)
    for name in figures:
        info = REGISTRY[name]
        shown = [ext for ext in ("png", "gif") if ext in info.outputs]
        assert shown, name
        for ext in shown:
            path = f"results/figures/{info.file_stem}.{ext}"
            width, height = out["images"].get(path, (0, 0))
            assert width > 0 and height > 0, f"{path} not shown as an image: {out['images']}"
        category = "Animation" if shown == ["gif"] else "Figures"
        assert name in cats[category] and info.title in cats[category], (name, cats[category])

    # the tables are results of their own, each caption rendering its table
    for label in ("study claims", "status counts per figure", "optimal stiffness",
                  "model parameters"):
        assert label in cats["Tables"], cats["Tables"]
    params = out["captions"]["results/tables/model_parameters.csv"]
    rows = _table_with(params["tables"], "name", "value", "unit", "source", "description")
    by_name = {r[0]: r for r in rows[1:]}
    assert by_name["MODEL_VERSION"][1] == str(eelpipe.MODEL_VERSION)
    assert by_name["eelpipe_version"][1] == eelpipe.__version__
    for name, value in config["sim_overrides"].items():
        assert by_name[name][1:4:2] == [str(float(value)) if isinstance(value, float)
                                        else str(value), "config sim_overrides"], by_name[name]
    assert f"Model version {eelpipe.MODEL_VERSION}" in params["text"]
    outcome = out["captions"]["results/tables/figure_outcomes.csv"]
    assert _table_with(outcome["tables"], "figure", "buckled") == counts
    opt = out["captions"]["results/tables/optimal_stiffness.csv"]
    assert _table_with(opt["tables"], "E_best_speed_Pa") == optimal
