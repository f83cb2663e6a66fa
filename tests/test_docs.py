"""Every ``docs/model.md §X.Y`` citation in the repository lands on a section of docs/model.md, every
file path cited in a comment, data file or document exists, and the shorthand section numbers
(``model §N``, ``docs/architecture.md §N``, docs/model.md's own) resolve."""

from __future__ import annotations

import os
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "docs" / "model.md"
SKIP_DIRS = {".git", ".venv", "build", "dist", "runs", "__pycache__", ".pytest_cache", ".ruff_cache"}
SUFFIXES = {".py", ".c", ".h", ".md", ".toml", ".xml", ".txt", ".cfg", ".ini"}

# "docs/model.md" then one or more references: §1.2, §5.3-5.4, §1-§2, "§3.7 and §3.8 items 10-14"
_NUM = r"\d+(?:\.\d+)?"
_REF = rf"§{_NUM}(?:\s*[-–]\s*§?{_NUM})?(?:\s+items?\s+\d+(?:\s*[-–]\s*\d+)?(?:\s*(?:,|and)\s*\d+)*)?"
CITATION = re.compile(rf"docs/model\.md((?:\s*(?:,|and|;)?\s*{_REF})+)")
REF = re.compile(rf"§({_NUM})(?:\s*[-–]\s*§?({_NUM}))?(?:\s+items?\s+(\d+(?:\s*[-–]\s*\d+)?(?:\s*(?:,|and)\s*\d+)*))?")


def _sections() -> set[str]:
    out = set()
    for line in MODEL.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^#{2,4}\s+(\d+(?:\.\d+)*)\.?\s", line)
        if m:
            out.add(m.group(1))
    return out


def _corrections() -> set[int]:
    """Item numbers of the §3.8 table (rows "| N | ...")."""
    text = MODEL.read_text(encoding="utf-8")
    body = text.split("### 3.8", 1)[1].split("\n## ", 1)[0]
    return {int(m) for m in re.findall(r"^\|\s*(\d+)\s*\|", body, flags=re.M)}


def _expand(first: str, last: str | None) -> list[str]:
    if last is None:
        return [first]
    a, b = first.split("."), last.split(".")
    if len(a) == len(b) == 1:
        return [str(k) for k in range(int(a[0]), int(b[0]) + 1)]
    if len(a) == len(b) == 2 and a[0] == b[0]:
        return [f"{a[0]}.{k}" for k in range(int(a[1]), int(b[1]) + 1)]
    return [first, last]


def _items(text: str) -> list[int]:
    out = []
    for part in re.split(r"\s*(?:,|and)\s*", text.strip()):
        lo, _, hi = part.partition("-") if "-" in part else part.partition("–")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def _citations():
    for dirpath, dirnames, filenames in os.walk(ROOT):
        dirnames[:] = [d for d in dirnames if d not in SKIP_DIRS and not d.endswith(".egg-info")]
        for name in filenames:
            path = Path(dirpath) / name
            if path.suffix not in SUFFIXES or path == Path(__file__).resolve():
                continue
            text = path.read_text(encoding="utf-8", errors="replace")
            for m in CITATION.finditer(text):
                line = text.count("\n", 0, m.start()) + 1
                yield path.relative_to(ROOT), line, m.group(1)


def test_every_model_citation_resolves():
    sections, items = _sections(), _corrections()
    assert {"1.1", "1.2", "1.4", "2.1", "2.3", "3.2", "3.7", "3.8", "4.3", "5.1", "5.2", "7"} <= sections
    assert items == set(range(1, 24))
    found, dangling = 0, []
    for path, line, refs in _citations():
        for m in REF.finditer(refs):
            found += 1
            for sec in _expand(m.group(1), m.group(2)):
                if sec not in sections:
                    dangling.append(f"{path}:{line}: §{sec}")
            if m.group(3):
                for k in _items(m.group(3)):
                    if k not in items:
                        dangling.append(f"{path}:{line}: §{m.group(1)} item {k}")
    assert found > 30, "the citation pattern no longer matches the code's citations"
    assert not dangling, "citations of sections docs/model.md does not have:\n" + "\n".join(dangling)


def test_the_checker_rejects_a_dangling_citation():
    sections = _sections()
    refs = CITATION.search("see docs/model.md §9.9 and §3.8 items 30-31").group(1)
    bad = [s for m in REF.finditer(refs) for s in _expand(m.group(1), m.group(2)) if s not in sections]
    assert bad == ["9.9"]
    assert [k for m in REF.finditer(refs) if m.group(3) for k in _items(m.group(3))] == [30, 31]


def test_no_code_cites_files_outside_the_repository():
    offenders = []
    for dirpath, dirnames, filenames in os.walk(ROOT):
        dirnames[:] = [d for d in dirnames if d not in SKIP_DIRS and not d.endswith(".egg-info")]
        for name in filenames:
            path = Path(dirpath) / name
            if path.suffix not in SUFFIXES or path == Path(__file__).resolve():
                continue
            text = path.read_text(encoding="utf-8", errors="replace")
            for word in ("shared/contracts.md", "model-and-control.md", "mujoco-hydrodynamics.md", "../shared"):
                if word in text:
                    offenders.append(f"{path.relative_to(ROOT)}: {word}")
    assert not offenders, offenders


def _doc_paths(doc: Path) -> list[str]:
    text = doc.read_text(encoding="utf-8")
    return sorted({m for m in re.findall(r"`([\w./-]+/[\w./-]*)`", text)
                   if re.search(r"\.(py|c|toml|xml|md|csv)$|/$", m)})


def test_files_named_by_the_design_documents_exist():
    """docs/model.md and docs/architecture.md point at code by path: every path must exist, and a
    name given as `file` (`name`) must occur in that file, so the documents stay one hop from the code."""
    missing = []
    for doc in (MODEL, ROOT / "docs" / "architecture.md"):
        for rel in _doc_paths(doc):
            if not (ROOT / rel).exists() and not (ROOT / "auv_mj" / rel).exists():
                missing.append(f"{doc.name}: {rel}")
        text = doc.read_text(encoding="utf-8")
        for rel, names in re.findall(r"`([\w/]+\.(?:py|c))` \(([^)]*)\)", text):
            path = ROOT / rel
            if path.exists():
                source = path.read_text(encoding="utf-8")
                for name in re.findall(r"`([A-Za-z_][\w.]*)`", names):
                    if name.rsplit(".", 1)[-1] not in source:
                        missing.append(f"{doc.name}: {name} in {rel}")
    assert len(_doc_paths(MODEL)) > 10
    assert not missing, missing


# -- file paths and section numbers cited anywhere: comments, data files, docs -----------------------

#: a repository path cited in a comment, docstring, data file or document, e.g. `auv_mj/loop/compiled.py`
CITED_PATH = re.compile(r"(?<![\w./-])((?:auv_mj|controllers|mjcf|docs|tests|scripts)/[\w./-]*\w"
                        r"\.(?:py|c|h|toml|xml|md|csv))\b")
#: installed names of the folders mapped into the package (pyproject.toml package-dir)
MAPPED = {"auv_mj/controllers/": "controllers/", "auv_mj/mjcf/": "mjcf/"}


def _text_files():
    for dirpath, dirnames, filenames in os.walk(ROOT):
        dirnames[:] = [d for d in dirnames if d not in SKIP_DIRS | {"typings"} and not d.endswith(".egg-info")]
        for name in filenames:
            path = Path(dirpath) / name
            if path == Path(__file__).resolve():   # this file quotes bad examples
                continue
            if path.suffix in SUFFIXES or name in ("run", "MANIFEST.in"):
                yield path, path.read_text(encoding="utf-8", errors="replace")


def _exists(rel: str) -> bool:
    for installed, source in MAPPED.items():
        if rel.startswith(installed):
            rel = source + rel[len(installed):]
    return (ROOT / rel).exists()


def test_every_cited_file_path_exists():
    found, stale = 0, []
    for path, text in _text_files():
        for m in CITED_PATH.finditer(text):
            found += 1
            if not _exists(m.group(1)):
                stale.append(f"{path.relative_to(ROOT)}:{text.count(chr(10), 0, m.start()) + 1}: {m.group(1)}")
    assert found > 100, "the path pattern no longer matches the repository's citations"
    assert not stale, "cited files that do not exist:\n" + "\n".join(stale)


def test_the_path_checker_rejects_a_stale_path():
    text = "see auv_mj/model.py and auv_mj/physics/model.py, auv_mj/controllers/pd.py, auv_mj/PathFollowing-v0"
    cited = [m.group(1) for m in CITED_PATH.finditer(text)]
    assert cited == ["auv_mj/model.py", "auv_mj/physics/model.py", "auv_mj/controllers/pd.py"]
    assert [_exists(c) for c in cited] == [False, True, True]


def _headings(doc: Path) -> set[str]:
    out = set()
    for line in doc.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^#{2,4}\s+(\d+(?:\.\d+)*)\.?\s", line)
        if m:
            out.add(m.group(1))
    return out


#: `§N` written after one of these (same line, shortly before) cites another work, not a document here
_EXTERNAL = re.compile(r"(?:\b(?:1[89]|20)\d\d[a-z]?|Li|paper|Fossen)\W{0,3}$")
SECTION = re.compile(r"§\s?(\d+(?:\.\d+)?)")


def _section_citations():
    """(file, line, document, section) of the shorthand citations: ``model §N``, ``docs/<doc>.md §N``
    (and what follows it on the line), every bare ``§N`` of docs/model.md, and the ``§N`` columns of
    docs/architecture.md's tables, which cite docs/model.md."""
    docs = {"model": MODEL, "architecture": ROOT / "docs" / "architecture.md", "hil": ROOT / "docs" / "hil.md"}
    for path, text in _text_files():
        for k, line in enumerate(text.splitlines(), 1):
            for m in SECTION.finditer(line):
                before = line[: m.start()]
                if _EXTERNAL.search(before[-12:]):
                    continue
                named = re.findall(r"docs/(model|architecture|hil)\.md", before)
                if named:
                    doc = named[-1]
                elif re.search(r"\bmodel\s+$", before):
                    doc = "model"
                elif path == MODEL or (path == docs["architecture"] and line.startswith("|")):
                    doc = "model"
                else:
                    continue
                yield path.relative_to(ROOT), k, doc, docs[doc], m.group(1)


def test_every_section_number_resolves():
    headings = {}
    found, dangling = 0, []
    for path, line, name, doc, sec in _section_citations():
        found += 1
        if doc not in headings:
            headings[doc] = _headings(doc)
        if sec not in headings[doc]:
            dangling.append(f"{path}:{line}: {name} §{sec}")
    assert found > 150, "the section pattern no longer matches the repository's citations"
    assert not dangling, "section numbers the documents do not have:\n" + "\n".join(dangling)


def test_ci_runs_the_readme_test_command_lint_and_types_first():
    """.ci/run holds no command of its own: it runs the README's, which lints and type-checks before
    the tests."""
    import subprocess

    script = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    awk = re.search(r"cmd=\$\(awk '([^']*)' README\.md\)", script)
    assert awk, "the .ci/run extraction changed"
    cmd = subprocess.run(["awk", awk.group(1), str(ROOT / "README.md")], capture_output=True, text=True,
                         check=True).stdout.strip()
    steps = [s.strip() for s in cmd.split("&&")]
    assert steps[0].startswith("python3 -m venv") and 'pip install -e ".[dev]"' in steps[1]
    assert steps[2:] == [".venv/bin/ruff check .", ".venv/bin/pyright", ".venv/bin/python -m pytest"]
    assert "pytest" not in script.replace("the tests", "")
    import tomllib

    dev = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]["dev"]
    assert {"ruff", "pyright", "pytest"} <= {re.split(r"[<>=;\[ ]", d)[0] for d in dev}
