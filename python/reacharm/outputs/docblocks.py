"""The numbers the docs quote, rewritten from a results directory.

    python -m reacharm.outputs.docblocks results            # rewrite the blocks (make docs)
    python -m reacharm.outputs.docblocks results --check    # exit 1 if a block differs

A doc marks a generated block with ``<!-- generated:NAME -->`` ... ``<!-- /generated:NAME -->``
on lines of their own; :data:`reacharm.outputs.docrules.BLOCKS` maps each NAME to the rule that
writes it from the files of ``make paper`` (``<scenario>/summary.json``,
``<scenario>/stability.json``) and of ``reacharm run scenarios/workspace_sweep.yaml``. A block
whose scenarios have no results in the directory is left as it is and reported as skipped.
"""

from __future__ import annotations

import argparse
import re
import sys
import textwrap
from pathlib import Path

from .atomic import replace_file
from .docrules import BLOCKS, MissingResults, Results

__all__ = ["DOCS", "render", "blocks_in", "doc_files", "update", "main"]

# the files that may hold blocks, relative to the repository root
DOCS = ("README.md", "scenarios/README.md", "docs/*.md", "modelica/README.md")

MARK = re.compile(r"^<!-- generated:(?P<name>[\w-]+) -->\n(?P<body>.*?)^<!-- /generated:(?P=name) -->$",
                  re.S | re.M)
WIDTH = 96  # the docs' line length; tables stay one row a line


def wrap(text: str) -> str:
    """Prose and bullets wrapped at WIDTH (a bullet's lines indented under it), tables as they are."""
    out = []
    for line in text.split("\n"):
        if line.startswith("|") or len(line) <= WIDTH:
            out.append(line)
            continue
        indent = "  " if line.startswith("- ") else ""
        # "ke = 5" stays on one line: a line that starts with "= 5" or "- 5" reads as markup
        glued = re.sub(r" ([=\-+]) ", "\0\\1\0", line)
        out += [part.replace("\0", " ") for part in textwrap.wrap(
            glued, WIDTH, subsequent_indent=indent, break_on_hyphens=False, break_long_words=False)]
    return "\n".join(out)


def render(name: str, results: Results, fmu=None) -> str:
    """The text of block ``name`` from ``results``; MissingResults if a scenario is not there."""
    block = BLOCKS[name]
    return wrap(block.rule(results, fmu) if block.needs_fmu else block.rule(results))


def doc_files(root) -> list[Path]:
    root = Path(root)
    return sorted({p for pattern in DOCS for p in root.glob(pattern)})


def blocks_in(text: str) -> list[tuple[str, str]]:
    """(name, body without its final newline) of every generated block of a doc."""
    return [(m["name"], m["body"].removesuffix("\n")) for m in MARK.finditer(text)]


def update(root, results_dir, *, check: bool = False, fmu=None) -> tuple[list[str], list[str]]:
    """Rewrite (or with ``check`` only compare) every block of the docs under ``root``.

    Returns (blocks that differ, blocks skipped for want of results), each as "file: name".
    """
    R = Results(results_dir)
    root = Path(root)
    differ, skipped = [], []
    for path in doc_files(root):
        text = path.read_text()
        rel = path.relative_to(root)
        unknown = [n for n, _ in blocks_in(text) if n not in BLOCKS]
        if unknown:
            raise ValueError(f"{rel}: unknown generated block(s) {', '.join(unknown)}; known: {', '.join(BLOCKS)}")

        def fill(m):
            try:
                new = render(m["name"], R, fmu)
            except MissingResults as e:
                skipped.append(f"{rel}: {m['name']} ({e})")
                return m[0]
            if new != m["body"].removesuffix("\n"):
                differ.append(f"{rel}: {m['name']}")
            return f"<!-- generated:{m['name']} -->\n{new}\n<!-- /generated:{m['name']} -->"

        new_text = MARK.sub(fill, text)
        if not check and new_text != text:
            write_text_atomic(path, new_text)
    return differ, skipped


def write_text_atomic(path: Path, text: str) -> None:
    replace_file(path, lambda tmp: tmp.write_text(text))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m reacharm.outputs.docblocks", description=__doc__.split("\n\n")[0])
    ap.add_argument("results", help="results directory (what `make paper` writes; also the workspace sweep's)")
    ap.add_argument("--root", default=".", help="repository root whose docs hold the blocks (default: .)")
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if a block differs")
    ap.add_argument("--fmu", help="plant FMU for the reproduction's Figs. 2, 3 (default: built if missing)")
    args = ap.parse_args(argv)
    try:
        differ, skipped = update(args.root, args.results, check=args.check, fmu=args.fmu)
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for s in skipped:
        print(f"skipped {s}")
    for d in differ:
        print(f"{'differs' if args.check else 'rewrote'} {d}")
    return 1 if args.check and differ else 0


if __name__ == "__main__":
    sys.exit(main())
