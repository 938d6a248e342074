"""PEER .AT2 and two-column CSV readers: exact values, and one clear error per bad input."""

import numpy as np
import pytest

from vlab.errors import InputError
from vlab.motion import load_motion, read_at2, read_csv

G = 9.80665  # m/s², written here rather than imported: the test's own truth

VALUES_G = [0.1234567e-02, -0.2345678e-02, 0.3456789e-01, -0.4567891e-01, 0.5678912e+00,
            -0.6789123e+00, 0.7891234e-03]
DATA_E15 = ("  .1234567E-02  -.2345678E-02   .3456789E-01  -.4567891E-01   .5678912E+00\r\n"
            "  -.6789123E+00   .7891234E-03\r\n")

HEAD = ("PEER NGA STRONG MOTION DATABASE RECORD\r\n"
        "Imperial Valley-06, 10/15/1979, Delta, 262\r\n"
        "ACCELERATION TIME SERIES IN UNITS OF G\r\n")

LAYOUTS = {
    "nga-west2": ("NPTS=      7, DT=   .0100 SEC,\r\n", 0.01),
    "old-peer": ("NPTS=  7, DT= .01000 SEC\r\n", 0.01),
    "numbers-first": ("   7   0.00500   NPTS, DT\r\n", 0.005),
}


def write(tmp_path, name, text, newline=""):
    p = tmp_path / name
    with open(p, "w", newline=newline) as fh:
        fh.write(text)
    return p


@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_at2_layouts_parse_to_exact_values(tmp_path, layout):
    line4, dt = LAYOUTS[layout]
    p = write(tmp_path, f"RSN1_{layout}.AT2", HEAD + line4 + DATA_E15)
    m = read_at2(p)
    assert m.dt == dt
    assert m.name == f"RSN1_{layout}"
    np.testing.assert_array_equal(m.acc, np.array(VALUES_G) * G)
    assert m.time[0] == 0.0 and m.duration == pytest.approx(6 * dt)


def test_at2_lf_line_endings_and_free_format_numbers(tmp_path):
    text = (HEAD + "NPTS=      7, DT=   .0100 SEC,\r\n").replace("\r\n", "\n")
    body = "0.001234567 -2.345678e-3\n0.03456789\t-0.04567891 0.5678912 -0.6789123\n7.891234E-4\n"
    m = read_at2(write(tmp_path, "free.at2", text + body))
    np.testing.assert_allclose(m.acc, np.array(VALUES_G) * G, rtol=1e-15)


def test_at2_fixed_width_fields_that_touch(tmp_path):
    body = "-0.1234567E-02-0.2345678E-02 0.3456789E-01\n"
    m = read_at2(write(tmp_path, "touch.AT2", HEAD + "NPTS= 3, DT= .0100 SEC\n" + body))
    np.testing.assert_allclose(m.acc, np.array([-0.1234567e-2, -0.2345678e-2, 0.3456789e-1]) * G,
                               rtol=1e-15)


def test_at2_through_load_motion(tmp_path):
    p = write(tmp_path, "rec.AT2", HEAD + LAYOUTS["nga-west2"][0] + DATA_E15)
    assert load_motion(str(p)).dt == 0.01


def one_line_error(excinfo, *needles):
    msg = str(excinfo.value)
    assert "\n" not in msg
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"
    return msg


BAD_AT2 = {
    # case: (header line 4, data, words that the message must contain)
    "no-npts-line": ("THIS LINE HAS NO COUNT\r\n", DATA_E15, ["NPTS", "line 4"]),
    "no-dt": ("NPTS=      7, SEC\r\n", DATA_E15, ["line 4", "no DT"]),
    "npts-not-integer": ("NPTS= 7.5, DT= .01 SEC\r\n", DATA_E15, ["line 4", "'7.5'", "whole number"]),
    "npts-not-a-number": ("NPTS= seven, DT= .01 SEC\r\n", DATA_E15, ["line 4", "'seven'"]),
    "dt-zero": ("NPTS= 7, DT= .0000 SEC\r\n", DATA_E15, ["line 4", "'.0000'", "> 0"]),
    "dt-negative": ("NPTS= 7, DT= -.0100 SEC\r\n", DATA_E15, ["line 4", "'-.0100'", "> 0"]),
    "dt-not-a-number": ("NPTS= 7, DT= abc SEC\r\n", DATA_E15, ["line 4", "'abc'"]),
    "too-few-values": ("NPTS=      8, DT=   .0100 SEC,\r\n", DATA_E15, ["NPTS=8", "7 values"]),
    "too-many-values": ("NPTS=      6, DT=   .0100 SEC,\r\n", DATA_E15, ["NPTS=6", "7 values"]),
    "non-numeric-value": ("NPTS=      7, DT=   .0100 SEC,\r\n",
                          DATA_E15.replace("-.6789123E+00", "-.67X9123E+00"),
                          ["line 6", "'-.67X9123E+00'", "not a number"]),
    "nan-value": ("NPTS=      7, DT=   .0100 SEC,\r\n", DATA_E15.replace(".7891234E-03", "NaN"),
                  ["line 6", "'NaN'", "finite"]),
}


@pytest.mark.parametrize("case", sorted(BAD_AT2))
def test_at2_malformed_raises_input_error(tmp_path, case):
    line4, data, needles = BAD_AT2[case]
    p = write(tmp_path, f"{case}.AT2", HEAD + line4 + data)
    with pytest.raises(InputError) as ei:
        read_at2(p)
    one_line_error(ei, str(p), *needles)


def test_at2_empty_and_missing_files(tmp_path):
    p = write(tmp_path, "empty.AT2", "")
    with pytest.raises(InputError) as ei:
        read_at2(p)
    one_line_error(ei, str(p), "empty")
    q = tmp_path / "nowhere.AT2"
    with pytest.raises(InputError) as ei:
        read_at2(q)
    one_line_error(ei, str(q), "no such file")
    with pytest.raises(InputError) as ei:
        load_motion(str(q))
    one_line_error(ei, "no such file")


def test_at2_velocity_file_refused(tmp_path):
    head = HEAD.replace("ACCELERATION TIME SERIES IN UNITS OF G", "VELOCITY TIME SERIES IN UNITS OF CM/S")
    p = write(tmp_path, "vel.AT2", head + LAYOUTS["nga-west2"][0] + DATA_E15)
    with pytest.raises(InputError) as ei:
        read_at2(p)
    one_line_error(ei, "velocity", "acceleration")


# ---------------------------------------------------------------------------------- CSV
@pytest.mark.parametrize("sep,header,newline", [
    (",", "time_s,acc_g\n", "\n"),
    (", ", "", "\r\n"),
    ("  ", "# comment line\nt a\n", "\n"),
    ("\t", "", "\n"),
    (";", "time;acc\n", "\n"),
])
def test_csv_variants_parse_to_exact_values(tmp_path, sep, header, newline):
    rows = "".join(f"{0.005 * k:.3f}{sep}{v!r}\n" for k, v in enumerate(VALUES_G))
    p = write(tmp_path, "rec.csv", (header + rows).replace("\n", newline))
    m = read_csv(p)
    assert m.dt == pytest.approx(0.005, rel=1e-12)
    np.testing.assert_array_equal(m.acc, np.array(VALUES_G) * G)
    assert m.name == "rec"


def test_csv_rounded_times_accepted_and_start_shifted(tmp_path):
    dt = 1.0 / 3000.0        # times printed with 6 decimals: not exactly uniform
    rows = "".join(f"{10.0 + dt * k:.6f},{0.1 * (k % 3)}\n" for k in range(3000))
    p = write(tmp_path, "rounded.txt", rows)
    m = load_motion(str(p))
    assert m.dt == pytest.approx(dt, rel=1e-6)
    assert len(m) == 3000 and m.time[0] == 0.0


BAD_CSV = {
    "non-uniform": ("0.00,0.1\n0.01,0.2\n0.02,0.3\n0.04,0.4\n0.05,0.5\n", ["line 4", "0.04", "uniform"]),
    "non-monotonic": ("0.00,0.1\n0.01,0.2\n0.01,0.3\n0.03,0.4\n", ["line 3", "0.01", "increas"]),
    "decreasing": ("0.00,0.1\n0.02,0.2\n0.01,0.3\n", ["line 3", "increas"]),
    "three-columns": ("t,a\n0.00,0.1,7\n0.01,0.2,7\n", ["line 2", "3 columns", "two columns"]),
    "one-column": ("0.00\n0.01\n", ["line 1", "1 columns", "two columns"]),
    "non-numeric": ("t,a\n0.00,0.1\n0.01,zero\n", ["line 3", "'zero'", "not a number"]),
    "one-row": ("t,a\n0.00,0.1\n", ["1 data rows", "at least two"]),
    "header-only": ("time,acc\n", ["0 data rows"]),
    "empty": ("", ["empty"]),
    "nan": ("0.00,0.1\n0.01,nan\n", ["line 2", "non-finite"]),
}


@pytest.mark.parametrize("case", sorted(BAD_CSV))
def test_csv_malformed_raises_input_error(tmp_path, case):
    text, needles = BAD_CSV[case]
    p = write(tmp_path, f"{case}.csv", text)
    with pytest.raises(InputError) as ei:
        read_csv(p)
    one_line_error(ei, str(p), *needles)


def test_csv_missing_file(tmp_path):
    q = tmp_path / "nothing.csv"
    with pytest.raises(InputError) as ei:
        read_csv(q)
    one_line_error(ei, str(q), "no such file")
