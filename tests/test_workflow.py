"""The Snakemake DAG: planning, config edits, and validation before any job (via the CLI, as users run it)."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


def plan(*args: str, results_dir: str | None = None) -> subprocess.CompletedProcess:
    """`snakemake -n` into an empty results folder (what a fresh clone plans, whatever results/ holds)."""
    import tempfile
    results_dir = results_dir or tempfile.mkdtemp(prefix="ftmodes-plan-")
    args = list(args)
    override = f"results_dir={results_dir}"
    if "--config" in args:
        args.insert(args.index("--config") + 1, override)
    else:
        args += ["--config", override]
    return subprocess.run([*SNAKEMAKE, "-n", "--quiet", "rules", *args], cwd=REPO,
                          capture_output=True, text=True, timeout=300)


def job_counts(output: str) -> dict[str, int]:
    return {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\w+)\s+(\d+)$", output, re.M)}


@pytest.mark.timeout(300)
def test_default_config_plans_twelve_shear_jobs():
    out = plan()
    assert out.returncode == 0, out.stderr
    counts = job_counts(out.stdout + out.stderr)
    assert counts["shear"] == 12
    assert counts["prepare_sample"] == 8  # the wet study reuses the Hertz narrow samples
    assert counts["wet_sample"] == 2
    assert counts["build_liggghts"] == 1


@pytest.mark.timeout(300)
def test_a_second_suction_adds_two_wet_chains():
    out = plan("--config", "suctions_kpa=[20,50]")
    assert out.returncode == 0, out.stderr
    counts = job_counts(out.stdout + out.stderr)
    assert counts["shear"] == 14
    assert counts["wet_sample"] == 4
    assert counts["prepare_sample"] == 8  # nothing upstream is duplicated


@pytest.mark.timeout(300)
def test_negative_suction_fails_before_planning():
    out = plan("--config", "suctions_kpa=[-5]")
    assert out.returncode != 0
    assert "suctions_kpa" in out.stderr + out.stdout
    assert "Job stats" not in out.stdout + out.stderr


@pytest.mark.timeout(300)
def test_quick_profile_plans_the_same_matrix():
    out = plan("--configfile", "config/quick.yaml")
    assert out.returncode == 0, out.stderr
    assert job_counts(out.stdout + out.stderr)["shear"] == 12


@pytest.mark.timeout(300)
def test_lint_is_clean():
    out = subprocess.run([*SNAKEMAKE, "--lint"], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr


#: the workflow's Snakemake files, as the Snakemake workflow catalog's convention formats them (snakefmt,
#: pinned in envs/requirements.txt, with the line length of pyproject.toml's [tool.snakefmt])
WORKFLOW_FILES = ["Snakefile", "workflow/rules"]


@pytest.mark.timeout(300)
def test_snakefmt_check_is_clean():
    out = subprocess.run([sys.executable, "-m", "snakefmt", "--check", *WORKFLOW_FILES], cwd=REPO,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout + out.stderr + subprocess.run(
        [sys.executable, "-m", "snakefmt", "--diff", *WORKFLOW_FILES], cwd=REPO, capture_output=True,
        text=True, timeout=300).stdout[-3000:]


@pytest.mark.timeout(300)
def test_snakefmt_check_fails_on_an_unformatted_rule(tmp_path):
    rules = tmp_path / "workflow" / "rules"
    rules.mkdir(parents=True)
    (tmp_path / "pyproject.toml").write_text((REPO / "pyproject.toml").read_text())
    text = (REPO / "workflow" / "rules" / "convert.smk").read_text()
    (rules / "convert.smk").write_text(text.replace("    output:\n", "    output :\n", 1))
    assert text != (rules / "convert.smk").read_text()
    out = subprocess.run([sys.executable, "-m", "snakefmt", "--check", "workflow/rules"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 1 and "would be changed" in out.stdout + out.stderr, out.stdout + out.stderr


def _rule_edges_of_dot(text: str) -> set[tuple[str, str]]:
    labels = dict(re.findall(r'^\s*(\d+)\[label = "(\w+)"', text, re.M))
    return {(labels[a], labels[b]) for a, b in re.findall(r"^\s*(\d+) -> (\d+)$", text, re.M)}


def _rule_edges_of_svg(text: str) -> set[tuple[str, str]]:
    labels = dict(re.findall(r'<g id="node\d+" class="node">\s*<title>(\d+)</title>.*?<text[^>]*>(\w+)</text>',
                             text, re.S))
    return {(labels[a], labels[b]) for a, b in re.findall(r"<title>(\d+)&#45;&gt;(\d+)</title>", text)}


@pytest.mark.timeout(300)
def test_docs_rule_graph_is_the_workflows():
    """docs/figures/rulegraph.svg (`make rulegraph`) shows the rules and dependencies the workflow has now."""
    out = subprocess.run([*SNAKEMAKE, "--quiet", "all", "--rulegraph"], cwd=REPO, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    workflow = _rule_edges_of_dot(out.stdout)
    assert ("shear", "convert_run") in workflow and ("report", "all") in workflow
    drawn = _rule_edges_of_svg((REPO / "docs" / "figures" / "rulegraph.svg").read_text())
    assert drawn == workflow, f"redraw it with `make rulegraph`: only drawn {drawn - workflow}, " \
                              f"only in the workflow {workflow - drawn}"


WIDE_LOOSE_FRICTIONS = "preparation={friction: {loose: {hertz: {narrow: 0.9, wide: [0.9, 1.3]}}}}"


@pytest.fixture(scope="module")
def touched_study(tmp_path_factory) -> Path:
    """A copy of the repository's workflow (its tracked files but the saved study state, which planning does
    not read) in which every output of the default study is present and recorded (`--touch`): the study of
    a user who has run it all. Shared by the edits below: they only plan (`-n`), which changes no output."""
    tree = tmp_path_factory.mktemp("touched-study")
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True)
    for name in files.stdout.split():
        src = REPO / name
        if src.is_file() and not name.startswith("study-state/"):
            dst = tree / name
            dst.parent.mkdir(parents=True, exist_ok=True)
            dst.write_bytes(src.read_bytes())
    summary = subprocess.run([*SNAKEMAKE, "--summary"], cwd=tree, capture_output=True, text=True,
                             timeout=300)
    assert summary.returncode == 0, summary.stderr
    for line in summary.stdout.splitlines()[1:]:
        path = tree / line.split("\t")[0]
        if path.name == "paper":  # directory output
            path.mkdir(parents=True, exist_ok=True)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.touch()
    touch = subprocess.run([*SNAKEMAKE, "--touch", "--cores", "1"], cwd=tree, capture_output=True,
                           text=True, timeout=300)
    assert touch.returncode == 0, touch.stderr
    unchanged = subprocess.run([*SNAKEMAKE, "-n"], cwd=tree, capture_output=True, text=True, timeout=300)
    assert "Nothing to be done" in unchanged.stdout + unchanged.stderr
    return tree


@pytest.mark.timeout(600)
@pytest.mark.parametrize("edit", ["suctions_kpa=[20,50]", "capillary={model: [toroidal, exact]}",
                                  WIDE_LOOSE_FRICTIONS],
                         ids=["second-suction", "exact-bridge-law", "second-prep-friction"])
def test_new_suction_reruns_only_the_new_wet_chains(touched_study, edit):
    """With every output of the default study present and recorded, adding a suction (or the exact bridge
    law beside the toroidal one) plans exactly the new wet chains plus the cross-run summary and report
    (which must include them): not one toroidal job. A second preparation friction of the Hertz wide loose
    samples (the paper's 0.9 kept) plans the one new sample's chain, and no job of the paper's samples."""
    tmp_path = touched_study
    more = subprocess.run([*SNAKEMAKE, "-n", "--quiet", "rules", "--config", edit],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert more.returncode == 0, more.stderr
    counts = job_counts(more.stdout + more.stderr)
    counts.pop("total")
    # The meniscus comparison plots every suction; whether it is re-planned depends on the params
    # metadata that --touch does (not) record, so it may or may not be listed here.
    counts.pop("capillary_comparison", None)
    expected = {"wet_sample": 2, "shear": 2, "convert_run": 2, "analyse_run": 2, "aggregate": 1, "report": 1,
                "study_dataset": 1, "all": 1}
    if "exact" in edit:  # both laws: their comparison table and figure too
        expected["bridge_law_comparison"] = 1
    if "suctions_kpa" in edit:  # two suctions: the sweep's tables and figure too
        expected["suction_sweep"] = 1
    if edit == WIDE_LOOSE_FRICTIONS:  # hertz-wide-loose-pf1.3-seed1, its σ* state and its dry run
        expected = {"prepare_sample": 1, "compress_sample": 1, "shear": 1, "convert_run": 1, "analyse_run": 1,
                    "aggregate": 1, "report": 1, "study_dataset": 1, "all": 1}
        jobs = subprocess.run([*SNAKEMAKE, "-n", "--config", edit], cwd=tmp_path, capture_output=True, text=True,
                              timeout=300)
        assert set(re.findall(r"sample_id=([\w.-]+)", jobs.stdout + jobs.stderr)) == {"hertz-wide-loose-pf1.3-seed1"}
    assert counts == expected
