"""The documentation: its tables come from the results files (never typed), the results files
agree with the JSON they were made from, the env cards hold what the code and the leaderboard
say, and the built site opens in a browser without errors."""

from __future__ import annotations

import csv
import functools
import http.server
import importlib.util
import json
import lzma
import os
import re
import shutil
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
RESULTS = ROOT / "benchmarks" / "results"


def load(path: Path) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"doc_{path.stem}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def generate() -> ModuleType:
    return load(DOCS / "generate.py")


def pages() -> list[Path]:
    return sorted(DOCS.glob("*.md"))


def test_every_table_marker_resolves_to_a_table(generate: ModuleType) -> None:
    markers = 0
    for page in pages():
        text = page.read_text()
        markers += len(generate.MARKER.findall(text))
        rendered = generate.include_tables(text)
        assert "<!-- table:" not in rendered, page.name
    assert markers >= 8


def test_a_bad_marker_is_refused_by_name(generate: ModuleType) -> None:
    with pytest.raises(ValueError, match="no file"):
        generate.include_tables("<!-- table: benchmarks/results/nothing.md -->")
    with pytest.raises(ValueError, match="has 1 table"):
        generate.include_tables("<!-- table: benchmarks/results/heldout.md 2 -->")


def test_no_page_holds_a_typed_copy_of_a_results_table(generate: ModuleType) -> None:
    """A table of figures in the docs or the README is a marker the build fills in (the README's
    summary block is checked against its file by test_protocol4): a typed copy goes stale."""
    readme = (ROOT / "README.md").read_text()
    readme = re.sub(r"<!-- leaderboard-summary -->.*?<!-- /leaderboard-summary -->", "", readme, flags=re.S)
    texts = {p.name: p.read_text() for p in pages()} | {"README.md": readme}
    sources = {p.name: generate.result_text(p) for p in RESULTS.glob("*.md")}
    curves = ["imitation_curves", "imitation_gru_curves"]
    sources |= {name: generate.result_text(RESULTS / name) for name in [*generate.JSON_TABLES, *curves]}
    sources |= {
        f"LEADERBOARD.csv {name}": make(generate._leaderboard_rows())
        for name, make in generate.LEADERBOARD_TABLES.items()
    }
    for source, made in sources.items():
        for table in generate.tables(made):
            body = [row.replace("](", "](results/") for row in table[2:]] or table[:1]
            plain = table[2:] or table[:1]
            for name, text in texts.items():
                copied = all(row in text for row in plain) or all(row in text for row in body)
                assert not copied, f"{name} holds a typed copy of a table of {source}: use a table marker"


def test_the_pictures_a_table_links_point_into_the_sites_results(generate: ModuleType) -> None:
    text = generate.include_tables("<!-- table: benchmarks/results/failure_gallery.md -->", depth=1)
    links = re.findall(r"\]\(([^)]+\.png)\)", text)
    assert links and all(link.startswith("../results/failure_kind_") for link in links)


def test_the_committed_result_tables_are_what_their_json_makes(generate: ModuleType) -> None:
    """Each committed markdown table is its script's table of the committed JSON: a rerun whose
    JSON was committed without its table (or a table mended by hand) fails here."""
    reproduction = generate.benchmark_module("paper_reproduction")
    rows = json.loads((RESULTS / "paper_reproduction.json").read_text())
    assert (RESULTS / "paper_reproduction.md").read_text() == reproduction.paper_table(rows) + "\n"
    heldout = json.loads(lzma.decompress((RESULTS / "heldout.json.xz").read_bytes()))
    assert (RESULTS / "heldout.md").read_text().startswith(reproduction.heldout_table(heldout) + "\n")
    physics = generate.benchmark_module("physics")
    rows = json.loads((RESULTS / "physics_acceptance.json").read_text())
    presets = [r for r in rows if "backend" not in r]
    families = [r for r in rows if "backend" in r]
    made = physics.acceptance_table(presets, physics.WEBOTS + physics.PAPER) + "\n" + physics.family_table(families)
    assert (RESULTS / "physics_acceptance.md").read_text() == made


def test_a_card_per_preset_and_family_with_the_codes_facts(generate: ModuleType) -> None:
    import cellular_ants_env as ca

    assert generate.card_names() == [*ca.PRESETS, *ca.FAMILIES]
    card, picture = generate.env_card("paper_rect")
    assert picture.startswith(b"\x89PNG")
    assert "| registered id | `cellular_ants/paper_rect-v4` |" in card
    assert "| grid | 21 x 25 cells |" in card and "| robots | 10 (2 groups of 5) |" in card
    env = ca.parallel_env("paper_rect")
    for field, part in env.layout.slices.items():
        assert f"| `{field}` | {part.start}-{part.stop - 1} | {part.stop - part.start} |" in card
    assert "| `collision` | 0.5 |" in card and "| 8 | NW (-1, -1) |" in card
    card, _ = generate.env_card("labyrinths")  # out of distribution: a held-out map, said so
    assert "`labyrinths/1000000` (its first held-out map" in card


def test_a_cards_leaderboard_rows_are_the_csvs(generate: ModuleType) -> None:
    card, _ = generate.env_card("traps")
    with open(RESULTS / "LEADERBOARD.csv", newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["suite"] in ("traps", "hard_physics")]
    assert rows
    for r in rows:
        line = (
            f"| {r['suite']} | {r['policy']} | {r['episodes']} | {float(r['success_rate']):.2f} "
            f"| {float(r['clean_rate']):.2f} |"
        )
        assert line in card, line


def test_a_tutorial_page_shows_the_code_and_what_it_printed(generate: ModuleType, tmp_path: Path) -> None:
    script = tmp_path / "t.py"
    script.write_text('"""Say hello.\n\nA line of text.\n"""\n\nprint("hello")\n')
    page = generate.tutorial_page(script, "hello\n", 0.25)
    assert page.startswith("# Say hello\n\nA line of text.")
    assert '```python\nprint("hello")\n```' in page and "```text\nhello\n```" in page and "(0.2 s)" in page


# -- the built site, in a browser ------------------------------------------------------------


def need(tool: str, found: bool) -> None:
    if not found:
        if os.environ.get("CELLULAR_ANTS_REQUIRE_BROWSER"):
            pytest.fail(f"CELLULAR_ANTS_REQUIRE_BROWSER is set and {tool} is missing")
        pytest.skip(f"{tool} is not installed")


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """The site built with ``mkdocs build --strict`` (tutorials run), served on a local port."""
    need("mkdocs (the docs extra)", importlib.util.find_spec("mkdocs") is not None)
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    built = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env=env,
        check=False,
    )
    assert built.returncode == 0, built.stderr[-3000:]
    handler = functools.partial(QuietHandler, directory=str(out))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: Any) -> None:
        pass


@pytest.mark.slow
@pytest.mark.parametrize(
    ("path", "expect"),
    [
        ("", "cellular-ants-env"),
        ("cards/traps/", "On the leaderboard"),
        ("evaluation/", "probability of improvement"),
        ("tutorials/replay/", "What it printed"),
        ("api/", "CellularAntsEnv"),
    ],
)
def test_the_site_opens_without_errors(site: str, path: str, expect: str, tmp_path: Path) -> None:
    from cellular_ants_env.render.browser import Page, find_chromium

    need("Chromium", find_chromium() is not None)
    with Page(width=1300, height=900) as page:
        page.open(f"{site}/{path}")
        page.wait_for("document.querySelector('.md-content') !== null")
        assert expect in page.evaluate("document.body.innerText")
        broken = page.evaluate(
            "Array.from(document.images).filter(i => i.complete && i.naturalWidth === 0).map(i => i.src)"
        )
        assert broken == []
        if path == "tutorials/replay/":  # the replay the tutorial wrote, playing inside the page
            page.wait_for("document.querySelector('iframe').contentDocument.body.dataset.ready === '1'")
        shot = page.screenshot(tmp_path / f"site_{path.strip('/').replace('/', '_') or 'index'}.png")
        assert not page.errors, page.errors
    folder = os.environ.get("CELLULAR_ANTS_SCREENSHOTS")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(folder) / shot.name)


def test_the_spec_card_names_the_registered_version() -> None:
    from cellular_ants_env.env.parallel import CellularAntsEnv
    from cellular_ants_env.registration import VERSION

    assert f"**Spec card** (version ``v{VERSION}``" in (CellularAntsEnv.__doc__ or "")


def test_every_table_has_a_blank_line_above_it(generate: ModuleType) -> None:
    """Python-Markdown (MkDocs) reads a table glued to the line above as text (GitHub does not)."""
    for page in pages():
        lines = generate.include_tables(page.read_text()).splitlines()
        fence = False
        for above, line in zip(["", *lines], lines):
            fence ^= line.startswith("```")
            if not fence and line.startswith("|") and above.strip() and not above.startswith("|"):
                raise AssertionError(f"{page.name}: a table right below {above!r}")


def test_the_committed_packed_records_are_the_ones_their_hashes_name() -> None:
    """Every packed record of the results folder has its SHA-256 beside it, and holds it."""
    import hashlib

    packs = sorted(RESULTS.glob("*.xz"))
    assert {p.name for p in packs} >= {"episodes.jsonl.xz", "learned_episodes.jsonl.xz", "heldout.json.xz"}
    for pack in packs:
        digest, name = (RESULTS / f"{pack.stem}.sha256").read_text().split()
        assert name == pack.stem
        assert hashlib.sha256(lzma.decompress(pack.read_bytes())).hexdigest() == digest, pack.name


def test_the_ablation_runs_every_addition_and_what_needs_it(generate: ModuleType) -> None:
    """``benchmarks/ca_ablation.py``: a column per addition switched off (taking the additions
    that need it along, or the policy refuses), each a policy that builds; its table counts the
    episodes of the JSON."""
    from cellular_ants_env.policies import CARulePolicy
    from cellular_ants_env.policies.rules import ADDITIONS, DECLARED

    ablation = generate.benchmark_module("ca_ablation")
    configs = ablation.configs()
    assert set(configs) == {"extended", "paper", *(f"-{name}" for name in ADDITIONS)}
    import cellular_ants_env as ca

    env = ca.parallel_env("paper_rect")
    for label, options in configs.items():
        policy = CARulePolicy(env, seed=0, **options)
        if label.startswith("-"):
            assert label[1:] not in policy.additions
            assert all(label[1:] not in a.needs for a in DECLARED if a.name in policy.additions)
    episodes = [
        {"family": "rects", "seed": 0, "config": "extended", "success": True, "clean": False},
        {"family": "rects", "seed": 1, "config": "extended", "success": True, "clean": True},
        {"family": "rects", "seed": 0, "config": "paper", "success": False, "clean": False},
    ]
    result = {"configs": {"extended": {}, "paper": {}}, "maps": 2, "seeds": "training", "episodes": episodes}
    made = ablation.table(result)
    assert made.splitlines()[-1] == "| rects | 2 / 1 | 0 / 0 |"
