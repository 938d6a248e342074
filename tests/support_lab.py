"""examples/frame_on_table with a computed SDOF support under it (the LAB_GUIDE's variant).

The support: 4000 kg, 4e6 N/m, 4000 N·s/m; a table partition with a loop (the
load cell's force fed back). Used by the shake-table kind's, planning's and
iterate's tests.
"""

import shutil
from pathlib import Path

TABLE_ONLY = Path(__file__).resolve().parents[1] / "examples" / "frame_on_table" / "frame_on_table.toml"
SUPPORT = '[substructure]\nmasses = [4000.0]\nstiffnesses = [4.0e6]\ndampings = [4000.0]\n\n'


def support_lab(tmp_path) -> Path:
    """A copy of the example (TOML and MJCF) in ``tmp_path/lab`` with the support added; its TOML."""
    d = tmp_path / "lab"
    shutil.copytree(TABLE_ONLY.parent, d)
    f = d / TABLE_ONLY.name
    text = f.read_text()
    assert '[partition]\ntype = "table"' in text
    f.write_text(text.replace('[partition]\ntype = "table"', SUPPORT + '[partition]\ntype = "table"') + '\n')
    return f
