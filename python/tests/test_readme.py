"""The README's Python example of "Using the library" runs as written (from the
repository's root, where its paths are)."""

import os
import re

from conftest import REPO


def test_the_readme_python_example_runs(capsys):
    text = (REPO / "README.md").read_text()
    start = text.index("## Using the library")
    section = text[start:text.index("\n## ", start + 1)]
    blocks = re.findall(r"```python\n(.*?)```", section, re.S)
    assert len(blocks) == 1
    cwd = os.getcwd()
    os.chdir(REPO)
    try:
        exec(compile(blocks[0], "README.md", "exec"), {})
    finally:
        os.chdir(cwd)
    assert "Datum: sphere" in capsys.readouterr().out
