"""ub-3story's lab file with another top substructure (what ``structure.top_storeys`` set)."""

from __future__ import annotations

import re
from pathlib import Path

from vlab.labs import shipped_lab_file


def lab_with_top(tmp_path: Path, n_top: int) -> str:
    """A copy of ub-3story's lab file with ``n_top`` computed storeys above the built one.

    Every storey as the shipped ones (50 kg, 5e4 N/m, 350 N·s/m); the specimen file the
    shipped asset.
    """
    src = shipped_lab_file("ub-3story")
    text = src.read_text()
    n = 1 + n_top
    sub = (f"[substructure]\nmasses = {[50.0] * n}\nstiffnesses = {[50000.0] * n}\n"
           f"dampings = {[350.0] * n}\n\n")
    text, count = re.subn(r"\[substructure\].*?\n\n", sub, text, flags=re.S)
    assert count == 1
    text = text.replace('file = "../../assets/ub-3story.xml"',
                        f'file = "{(src.parent / "../../assets/ub-3story.xml").resolve()}"')
    out = Path(tmp_path) / f"ub_top{n_top}.toml"
    out.write_text(text)
    return str(out)
