"""The Python examples of docs/python.md run as shown: every ```python block (not the
```python norun ones: clusters, HPC jobs), in order in one namespace as in a notebook, in a
copy of the repository's scenarios/ so that nothing lands in the repository."""

from __future__ import annotations

import shutil

from conftest import REPO


def blocks(text: str):
    out, info, lines = [], None, []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("```"):
            if info is None:
                info, lines = stripped[3:].strip(), []
            else:
                words = info.split()
                if words[:1] == ["python"] and "norun" not in words:
                    out.append("\n".join(lines))
                info = None
            continue
        if info is not None:
            lines.append(line)
    return out


def test_python_md_examples_run(tmp_path, monkeypatch, capsys):
    code = blocks((REPO / "docs" / "python.md").read_text())
    assert len(code) >= 3
    shutil.copytree(REPO / "scenarios", tmp_path / "scenarios")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for i, block in enumerate(code):
        exec(compile(block, f"docs/python.md block {i + 1}", "exec"), namespace)
    assert (tmp_path / "results" / "example-plant" / "summary.json").is_file()
