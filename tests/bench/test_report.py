"""The benchmark report: Markdown tables, and every plot it links written as a PNG."""

from __future__ import annotations

import re
from pathlib import Path

from core.bench.barn import load_barn
from core.bench.report import ReportOptions, write_report
from core.bench.runner import attach_references, make_barn_jobs, run_jobs, summarise
from core.datasets import data_dir

BARN_DIR = data_dir("barn")


def test_report_links_existing_plots_and_puts_barn_beside_dwa(tmp_path):
    worlds = load_barn(BARN_DIR, [36, 72])
    jobs = attach_references(
        make_barn_jobs(worlds, ["p3at"], ["bbfh", "vfh"], ["none", "thesis"], 1)
    )
    results = run_jobs(jobs, workers=1)
    opts = ReportOptions(controllers=("bbfh", "vfh"), max_time_s=15.0)
    md = write_report(tmp_path, results, summarise(results), worlds, options=opts)
    text = md.read_text()
    assert md == tmp_path / "benchmarks.md"
    links = re.findall(r"!\[[^\]]*\]\((benchmarks/[^)]+\.png)\)", text)
    names = {Path(link).name for link in links}
    for expected in (
        "barn_success.png",
        "controllers_paths.png",
        "controllers_steering.png",
        "controllers_speed.png",
        "controllers_compute.png",
        "controllers_power.png",
        "windows_paths.png",
        "narrow_paths.png",
        "noisy_paths.png",
    ):
        assert expected in names, expected
    for link in links:
        png = tmp_path / link
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.stat().st_size < 200_000
    assert "| 36 | 1.000 |" in text  # world 36 beside its DWA success
    assert "vfh 25x25" in text and "bbfh 33x33" in text
    assert "| bbfh | 4 |" in text  # the overall summary row: two worlds, two noise models
    assert "## Summary per controller: BARN, sonar noise thesis" in text
    assert "(BARN, sonar noise none)" in text
    assert "### Steering variation relative to vfh on the same runs (all runs)" in text
    steering = text.split("### Steering variation")[1].split("##")[0]
    assert re.search(r"\| bbfh \| 4 \| \d+\.\d{3} \|", steering)  # paired with every vfh run
