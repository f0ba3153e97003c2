"""The Python in docs/python.md and README.md runs as written: each file's
```python blocks in order, in one namespace, from the repository root."""

import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def blocks(path: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", path.read_text(), flags=re.S | re.M)


@pytest.mark.parametrize("name", ["docs/python.md", "README.md"])
def test_python_blocks_run(name, monkeypatch):
    code = blocks(ROOT / name)
    assert code, f"{name} has no python blocks"
    monkeypatch.chdir(ROOT)
    ns: dict = {}  # the blocks import what they use
    for i, b in enumerate(code):
        try:
            exec(compile(b, f"{name}, python block {i + 1}", "exec"), ns)
        except Exception as e:  # pragma: no cover - the message is the point
            raise AssertionError(f"{name}, python block {i + 1} failed: {e!r}\n{b}") from e
