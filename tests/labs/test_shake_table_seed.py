"""The shake-table kind's seed hook (``[lab] analysis``, :mod:`vlab.labs.shake_table.seed`).

On the LAB_GUIDE's frame on a computed support (``tests/support_lab.py``): the
kind's own :class:`SeedAnalysis` named in the file changes nothing; an
analysis of its own (a module written here) adds a parameter the file sets,
report sections before and after the run, its reference structure and its
own ``identify``/``stability``/``plan``; a bad entry is the displacement
kind's one-line error naming this kind's class.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from vlab.cli import main
from vlab.labfile import load_lab_file
from vlab.labs.shake_table.seed import SeedAnalysis
from vlab.params import ParamSet
from vlab.rehearsal import rehearse

from tests.support_lab import support_lab

#: a seed analysis of its own: a parameter, sections, a stiffer reference, its own identify
MODULE = '''
import numpy as np
from vlab.hybrid.structure import LinearStructure
from vlab.labs.shake_table.seed import SeedAnalysis
from vlab.params import Param


class Criterion(SeedAnalysis):
    identify_assumptions = "the seed's own identification"

    def params(self):
        return (Param("check.drift_limit", 0.01, "m", "allowed top displacement", minimum=0.0),)

    def run_report(self, lab, p, ideal):
        out = super().run_report(lab, p, ideal)
        out["seed"] = {"drift_limit_m": p["check.drift_limit"], "ideal": ideal}
        return out

    def reference_structure(self, lab, p, record):
        w = lab.whole_structure(p)
        return LinearStructure(w.M, w.C, 2.0 * w.K, w.iota)

    def extra_report(self, lab, p, record, ideal):
        peak = float(np.max(np.abs(record["hybrid.floor4.disp"])))
        return {"criterion": {"peak_top_m": peak, "passed": peak < p["check.drift_limit"]}}

    def identify(self, lab, p, seed=None):
        return {"seed_identify": seed, "modes_hz": lab.modes_hz(p).tolist()}
'''


def _with(tmp_path, analysis: str, extra: str = ""):
    f = support_lab(tmp_path)
    text = f.read_text().replace('kind = "shake-table"', f'kind = "shake-table"\nanalysis = {analysis}')
    f.write_text(text + extra)
    return f


def test_the_kinds_own_analysis_changes_nothing(tmp_path):
    """Naming :class:`SeedAnalysis` itself: the same report sections and records, bit for bit."""
    bare = rehearse(str(support_lab(tmp_path / "a")), duration=0.3, ideal=True, seed=3)
    named = rehearse(str(_with(tmp_path / "b", '"vlab.labs.shake_table.seed:SeedAnalysis"')),
                     duration=0.3, ideal=True, seed=3)
    assert type(load_lab_file(_with(tmp_path / "c", '"vlab.labs.shake_table.seed:SeedAnalysis"'))
                .kind.analysis) is SeedAnalysis
    assert named.report["structure"] == bare.report["structure"]
    assert set(named.report) == set(bare.report)
    for col in ("hybrid.floor4.disp", "reference.floor1.abs_acc", "table.target"):
        assert np.array_equal(named.record[col], bare.record[col]), col


def test_an_analysis_of_its_own_is_asked_for_each_hook(tmp_path, monkeypatch):
    (tmp_path / "my_seed_criterion.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    f = _with(tmp_path, '"my_seed_criterion:Criterion"', "\n[parameters.check]\ndrift_limit = 0.02\n")
    preset = load_lab_file(f)
    lab = preset.kind
    assert type(lab.analysis).__name__ == "Criterion"
    assert {q.key: q.default for q in preset.params}["check.drift_limit"] == 0.02
    assert lab.identify_assumptions == "the seed's own identification"
    p = ParamSet(preset.params)
    assert lab.identify(p, seed=5) == {"seed_identify": 5, "modes_hz": lab.modes_hz(p).tolist()}
    res = rehearse(str(f), duration=1.0, ideal=True, seed=3)
    rep, rec = res.report, res.record
    assert rep["seed"] == {"drift_limit_m": 0.02, "ideal": True}
    assert "structure" in rep
    peak = float(np.max(np.abs(rec["hybrid.floor4.disp"])))
    assert rep["criterion"] == {"peak_top_m": pytest.approx(peak, rel=1e-12),
                                "passed": peak < 0.02}
    # the reference is the analysis's (doubled stiffness), not the whole structure the ideal
    # run reproduces: the hybrid floors no longer equal it
    bare = rehearse(str(support_lab(tmp_path / "bare")), duration=1.0, ideal=True, seed=3)
    d_own = np.max(np.abs(rec["hybrid.floor4.disp"] - rec["reference.floor4.disp"]))
    d_kind = np.max(np.abs(bare.record["hybrid.floor4.disp"] - bare.record["reference.floor4.disp"]))
    assert d_kind < 0.02 * peak < d_own, (d_kind, d_own, peak)
    assert np.array_equal(rec["hybrid.floor4.disp"], bare.record["hybrid.floor4.disp"])


def test_an_analysis_parameter_is_checked_like_the_kinds(tmp_path, monkeypatch, capsys):
    (tmp_path / "my_seed_criterion2.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    f = _with(tmp_path, '"my_seed_criterion2:Criterion"', "\n[parameters.check]\nlimit = 0.02\n")
    assert main(["describe", str(f)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "[parameters.check] limit" in err and "drift_limit" in err


@pytest.mark.parametrize("value,message", [
    ('"seed"', r"\[lab\] analysis = 'seed': expected MODULE:NAME of a SeedAnalysis class "
               r"\(vlab\.labs\.shake_table\.seed\)"),
    ('"no_such_module_y:A"', r"\[lab\] analysis = 'no_such_module_y:A': cannot import "
                             r"'no_such_module_y'"),
    # a displacement kind's analysis is not one of this kind's
    ('"vlab.labs.vrths_benchmark:VrthsAnalysis"',
     r"'VrthsAnalysis' is not a SeedAnalysis class in 'vlab.labs.vrths_benchmark'; expected "
     r"MODULE:NAME of a SeedAnalysis class \(vlab\.labs\.shake_table\.seed\)"),
    ('3', r"\[lab\] analysis = 3: expected MODULE:NAME"),
])
def test_a_bad_analysis_entry_is_a_one_line_error(tmp_path, capsys, value, message):
    f = _with(tmp_path, value)
    assert main(["rehearse", str(f), "--duration", "0.05", "--ideal"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f.name in err and re.search(message, err), err
