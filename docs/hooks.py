"""MkDocs hooks: the generated pages and files of the site (see ``docs/generate.py``).

* ``on_files``: the results folder's pictures and pages under ``results/``, an env card per
  preset and family under ``cards/`` (with its picture), the changelog, and each tutorial of
  ``docs/tutorials/`` run now (in a scratch folder, ``TUTORIAL_SECONDS`` each at most; a failing
  or overlong tutorial fails the build) with what it printed and the files it wrote; a tutorial
  whose imports are not installed is shown unrun and says so, unless ``CELLULAR_ANTS_DOCS_RUN_ALL``
  is set (CI), when it fails the build;
* ``on_page_markdown``: the table markers of every page replaced by the tables themselves.
"""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

sys.path.insert(0, str(Path(__file__).resolve().parent))
import generate

TUTORIAL_SECONDS = 300
#: Set (CI does): a tutorial whose imports are missing fails the build instead of being shown unrun.
RUN_ALL = "CELLULAR_ANTS_DOCS_RUN_ALL"
TUTORIALS = Path(__file__).resolve().parent / "tutorials"


def _run_tutorial(script: Path, folder: Path) -> tuple[str, float]:
    start = time.perf_counter()
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONHASHSEED": "0"}
    try:
        done = subprocess.run(
            [sys.executable, str(script)],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=TUTORIAL_SECONDS,
            env=env,
            check=False,
        )
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"tutorial {script.name} ran over {TUTORIAL_SECONDS} s") from None
    if done.returncode != 0:
        raise RuntimeError(f"tutorial {script.name} failed:\n{done.stderr[-3000:]}")
    return done.stdout, time.perf_counter() - start


def missing_modules(script: Path) -> list[str]:
    """The top-level modules a tutorial imports that are not installed here."""
    found = re.findall(r"^(?:from|import) ([A-Za-z_][\w]*)", script.read_text(), flags=re.M)
    return sorted({name for name in found if importlib.util.find_spec(name) is None})


def on_files(files: Files, config: Any) -> Files:
    for name in (*(p.name for p in sorted(generate.RESULTS.glob("*.png"))), *generate.RESULT_PAGES):
        files.append(File.generated(config, f"results/{name}", abs_src_path=str(generate.RESULTS / name)))
    for name in generate.card_names():
        card, picture = generate.env_card(name)
        files.append(File.generated(config, f"cards/{name}.md", content=card))
        files.append(File.generated(config, f"results/card_{name}.png", content=picture))
    changelog = (generate.ROOT / "CHANGELOG.md").read_text()
    files.append(File.generated(config, "changelog.md", content=changelog))
    with tempfile.TemporaryDirectory(prefix="cellular-ants-tutorial-") as scratch:
        for script in sorted(TUTORIALS.glob("*.py")):
            folder = Path(scratch) / script.stem
            folder.mkdir()
            missing = missing_modules(script)
            if missing and not os.environ.get(RUN_ALL):
                note = f"(not run when this site was built: {', '.join(missing)} not installed)"
                files.append(
                    File.generated(
                        config, f"tutorials/{script.stem}.md", content=generate.tutorial_page(script, note, 0.0)
                    )
                )
                continue
            output, seconds = _run_tutorial(script, folder)
            page = generate.tutorial_page(script, output, seconds)
            for written in sorted(folder.iterdir()):
                if written.suffix == ".html":  # a replay: shown in the page
                    page += f'\n## The page\n\n<iframe src="../{written.name}" width="100%" height="640"></iframe>\n'
                files.append(File.generated(config, f"tutorials/{written.name}", content=written.read_bytes()))
            files.append(File.generated(config, f"tutorials/{script.stem}.md", content=page))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    depth = page.file.src_uri.count("/")
    return generate.include_tables(markdown, depth)
