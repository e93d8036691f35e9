"""The shell commands of the README's bash blocks, as test_readme_commands.py maps them."""

from __future__ import annotations

import re
from pathlib import Path

README_PATH = Path(__file__).resolve().parents[2] / 'README.md'


def readme_commands() -> list[str]:
    readme = README_PATH.read_text()
    return [line.strip() for block in re.findall(r'```bash\n(.*?)```', readme, flags=re.DOTALL)
            for line in block.splitlines() if line.strip() and not line.startswith('#')]
