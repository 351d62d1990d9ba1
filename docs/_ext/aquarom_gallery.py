"""The example gallery: every script in ``examples/`` runs at build time; its output and figures appear.

Why not sphinx-gallery: the examples are plain command-line scripts (``python examples/x.py
[OUT_DIR]``, ``--plot FILE``, ``--small``), written to be run and tested as such, and they save
figures through :func:`aquarom.plotting.save_figure` rather than leaving pyplot figures open.
Rewriting them into sphinx-gallery's cell format would change what users run. So this step runs
each script as a user would (a fresh interpreter, an empty working directory, the small sizes the
tests use), collects the images it wrote and its stdout, and writes one page per example
(docstring, the source, the output, the figures) under ``docs/gallery/`` (generated, not in git).

Results are cached in ``docs/_build/.gallery-cache`` keyed by the example's text and a hash of the
library sources, so a rebuild that changed neither reruns nothing. A script that fails or runs past
:data:`TIMEOUT_S` is a build warning (an error under ``-W``) naming the script and its stderr.
"""

from __future__ import annotations

import ast
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from sphinx.util import logging

HERE = Path(__file__).resolve().parent
DOCS = HERE.parent
ROOT = DOCS.parent
EXAMPLES = ROOT / "examples"
GALLERY = DOCS / "gallery"
CACHE = DOCS / "_build" / ".gallery-cache"
TIMEOUT_S = 300
IMAGES = (".png", ".gif", ".svg", ".jpg")

#: How each example is run: its arguments ({out} = the output directory). The small sizes are the tests'.
ARGS: dict[str, list[str]] = {
    "aqua_fit_workflow": ["{out}"],
    "aqua_gait": ["--plot", "{out}/gait.png"],
    "aqua_quickstart": ["--plot", "{out}"],
    "quadruped_leg_kinematics": ["{out}"],
    "swimmer_custom_gait": ["--small"],
    "swimmer_quickstart": ["--small", "--plot", "{out}/quickstart.png"],
    "swimmer_sweep": ["--small"],
    "workbench_gait_sweep": ["{out}"],
    "workbench_mocap_compare": ["{out}"],
    "workbench_pool_trials": ["{out}"],
    "workbench_toy_sweep": ["{out}"],
}
ENV = {"AQUAROM_EXAMPLE_SMALL": "1", "AQUAROM_EXAMPLE_QUICK": "1", "MPLBACKEND": "Agg"}

logger = logging.getLogger(__name__)


def _src_hash() -> str:
    h = hashlib.sha256()
    for p in sorted((ROOT / "src" / "aquarom").rglob("*")):
        if p.is_file() and p.suffix in (".py", ".json", ".csv"):
            h.update(p.relative_to(ROOT).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()[:16]


def run_example(script: Path, src_hash: str) -> dict[str, Any]:
    """Run one example (or take its cached run): ``{name, rc, seconds, stdout, stderr, images, cached}``."""
    name = script.stem
    key = hashlib.sha256(script.read_bytes() + src_hash.encode() + json.dumps(ARGS.get(name, [])).encode())
    cache = CACHE / f"{name}-{key.hexdigest()[:16]}"
    if (cache / "run.json").exists():
        info = json.loads((cache / "run.json").read_text(encoding="utf-8"))
        if info["rc"] == 0:
            return {**info, "cached": True, "dir": str(cache)}
    with tempfile.TemporaryDirectory(prefix=f"gallery-{name}-") as tmp:
        out = Path(tmp)
        args = [a.replace("{out}", str(out)) for a in ARGS.get(name, [])]
        env = dict(os.environ, **ENV)
        src = str(ROOT / "src")
        env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
        start = time.monotonic()
        try:
            proc = subprocess.run(
                [sys.executable, str(script), *args],
                cwd=out,
                env=env,
                capture_output=True,
                text=True,
                timeout=TIMEOUT_S,
            )
            rc, stdout, stderr = proc.returncode, proc.stdout, proc.stderr
        except subprocess.TimeoutExpired as exc:
            rc, stdout, stderr = -1, str(exc.stdout or ""), f"ran past {TIMEOUT_S} s"
        seconds = time.monotonic() - start
        if cache.exists():
            shutil.rmtree(cache)
        cache.mkdir(parents=True)
        images = []
        for p in sorted(out.rglob("*")):
            if p.is_file() and p.suffix.lower() in IMAGES:
                target = cache / p.relative_to(out).as_posix().replace("/", "__")
                shutil.copyfile(p, target)
                images.append(target.name)
        info = {"name": name, "rc": rc, "seconds": round(seconds, 2), "stdout": stdout, "stderr": stderr}
        info["images"] = images
        (cache / "run.json").write_text(json.dumps(info), encoding="utf-8")
    return {**info, "cached": False, "dir": str(cache)}


def _docstring(script: Path) -> str:
    try:
        return ast.get_docstring(ast.parse(script.read_text(encoding="utf-8"))) or ""
    except SyntaxError:
        return ""


def _fence(text: str, lang: str = "text") -> list[str]:
    ticks = "````" if "```" in text else "```"
    return [f"{ticks}{lang}", *text.rstrip().splitlines(), ticks]


def example_page(script: Path, info: dict[str, Any]) -> str:
    doc = _docstring(script)
    title, _, rest = doc.partition("\n")
    name = script.stem
    lines = [f"# {name}", "", f"**{title.strip()}**", ""]
    if rest.strip():
        lines += ["How to run it:", "", *_fence(rest.strip(), "text"), ""]
    command = " ".join(["python", f"examples/{script.name}", *ARGS.get(name, [])]).replace("{out}", "OUT")
    lines += [
        f"Run for this page: `{command}`",
        f"(environment `{' '.join(f'{k}={v}' for k, v in ENV.items() if k != 'MPLBACKEND')}`),"
        f" {info['seconds']:.1f} s.",
        "",
        "## Output",
        "",
        *_fence(info["stdout"] or "(no output)"),
        "",
    ]
    if info["images"]:
        lines += ["## Figures", ""]
        for img in info["images"]:
            lines += [f"```{{image}} _images/{img}", f":alt: {img} written by {script.name}", ":width: 100%", "```", ""]
    lines += ["## Source", "", f"```{{literalinclude}} ../../examples/{script.name}", ":language: python", "```", ""]
    return "\n".join(lines)


def build_gallery(app: Any = None) -> list[dict[str, Any]]:
    scripts = sorted(EXAMPLES.glob("*.py"))
    src_hash = _src_hash()
    workers = max(1, min(2, os.cpu_count() or 1))
    start = time.monotonic()
    with ThreadPoolExecutor(max_workers=workers) as pool:
        runs = list(pool.map(lambda s: run_example(s, src_hash), scripts))
    logger.info(
        f"gallery: {len(runs)} examples in {time.monotonic() - start:.1f} s ({sum(r['cached'] for r in runs)} cached)"
    )
    GALLERY.mkdir(exist_ok=True)
    images = GALLERY / "_images"
    images.mkdir(exist_ok=True)
    wanted = {GALLERY / "index.md"}
    rows = []
    for script, info in zip(scripts, runs):
        if info["rc"] != 0:
            tail = "\n".join(info["stderr"].strip().splitlines()[-12:])
            logger.warning(f"gallery: examples/{script.name} failed (exit {info['rc']}):\n{tail}")
        for img in info["images"]:
            target = images / img
            source = Path(info["dir"]) / img
            if not target.exists() or target.read_bytes() != source.read_bytes():
                shutil.copyfile(source, target)
            wanted.add(target)
        page = GALLERY / f"{script.stem}.md"
        text = example_page(script, info)
        if not page.exists() or page.read_text(encoding="utf-8") != text:
            page.write_text(text, encoding="utf-8")
        wanted.add(page)
        title = _docstring(script).partition("\n")[0].strip()
        thumb = f"![]({'_images/' + info['images'][0]})" if info["images"] else ""
        rows.append(f"| [{script.stem}]({script.stem}.md) | {title.replace('|', '/')} | {thumb} |")
    index = [
        "# Example gallery",
        "",
        f"Every script in `examples/` ({len(scripts)}), run when these pages were built, with what it printed",
        "and the figures it wrote. Each runs as `python examples/NAME.py` from a checkout (the tests run",
        "them too). Built by `docs/_ext/aquarom_gallery.py`.",
        "",
        "| example | what it shows | figure |",
        "|---|---|---|",
        *rows,
        "",
        "```{toctree}",
        ":hidden:",
        "",
        *[s.stem for s in scripts],
        "```",
        "",
    ]
    text = "\n".join(index)
    if not (GALLERY / "index.md").exists() or (GALLERY / "index.md").read_text(encoding="utf-8") != text:
        (GALLERY / "index.md").write_text(text, encoding="utf-8")
    for p in list(GALLERY.glob("*.md")) + list(images.glob("*")):
        if p not in wanted:
            p.unlink()
    return runs


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", build_gallery)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
