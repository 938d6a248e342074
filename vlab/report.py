"""Writing a rehearsal's results: report.json, histories.csv (.mat), and the printed table."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vlab import strict_json
from vlab import atomic
from vlab.atomic import atomic_path


def write_outputs(result, out_dir, mat: bool = False) -> list[Path]:
    """Write ``report.json`` and ``histories.csv`` (and ``histories.mat``) into ``out_dir``.

    Each file is written atomically (:mod:`vlab.atomic`): a kill leaves the old
    file or the new one, never a truncated one.

    Returns
    -------
    list of Path
        The files written.
    """
    from vlab.rehearsal import history_columns

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "report.json", out / "histories.csv"]
    # histories first, the report last: a report on disk always has its histories beside it
    cols = history_columns(result.record)
    with atomic_path(paths[1]) as tmp:
        result.record.write_csv(tmp, cols)
    if mat:
        from scipy.io import savemat
        data = {c.replace(".", "_"): result.record[c] for c in cols}
        with atomic_path(out / "histories.mat") as tmp:
            savemat(tmp, data, long_field_names=True)
        paths.append(out / "histories.mat")
    atomic.write_text(paths[0], strict_json.dumps(result.report, indent=2) + "\n")
    return paths


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def table_control_line(tc: dict) -> str:
    """The report's line on the table's controller (``table_control``: PID or TVC, its gains, their source)."""
    g = tc["gains"]
    if tc["control"] == "pid":
        return (f"PID servo kp {g['kp_v_m']:.4g} V/m, velocity feed-forward "
                f"{g['velocity_feedforward']:.3g}, Δp {g['dp_gain_v_n']:.3g} V/N ({tc['source']})")
    line = (f"TVC ({tc['tuning']}) K_d {g['kd_v_m']:.4g} V/m, K_v {g['kv_v_s_m']:.4g} V·s/m, "
            f"K_a {g['ka_v_s2_m']:.4g} V·s²/m, K_vf {g['kvf_v_s_m']:.4g} V·s/m, "
            f"K_af {g['kaf_v_s2_m']:.4g} V·s²/m; {tc['source']}")
    if tc.get("identified"):
        i = tc["identified"]
        line += (f": valve {i['velocity_gain_m_s_v']:.3g} m/s/V, lag {i['valve_lag_ms']:.3g} ms, "
                 f"oil column {i['oil_column_hz']:.3g} Hz ζ {i['oil_column_damping']:.2g}; "
                 f"predicted {tc['predicted_rms_error_pct']:.3g} % RMS over "
                 f"{tc['band_hz'][0]:g}-{tc['band_hz'][1]:g} Hz, peak sensitivity "
                 f"{tc['peak_sensitivity']:.3g}")
    return line


def format_report(report: dict) -> str:
    """The compact human report printed by ``vlab rehearse``."""
    t = report["timing"]
    lines = [f"vlab rehearse {report['lab']}  —  {report['status'].upper()}"
             + ("  (ideal loading system)" if report.get("ideal") else "")]
    if report.get("abort_reason"):
        lines.append(f"  stopped: {report['abort_reason']}")
    m = report["motion"]
    lines.append(f"  motion      {m['name']}  PGA {m['pga_g']:.3f} g, {m['duration_s']:.2f} s")
    lines.append(f"  loop        {1 / t['dt_control_s']:.0f} Hz control, physics step "
                 f"{t['dt_physics_s'] * 1e3:.3g} ms; simulated {t['simulated_s']:.2f} s in "
                 f"{t['wall_s']:.2f} s: real-time factor {t['real_time_factor']:.1f}×")
    if report.get("seed") is not None:
        lines.append(f"  seed        {report['seed']}  (every random element; --seed N changes it)")
    if report.get("compensator"):
        lines.append(f"  compensator {report['compensator']}")
    if report["tracking"]:
        lines.append("  tracking    channel      delay ms   RMS err %   peak err %")
        for name, v in report["tracking"].items():
            lines.append(f"              {name:<12} {v['delay_ms']:8.2f}  {v['rms_error_pct']:10.2f}"
                         f"  {v['peak_error_pct']:11.2f}")
    if report.get("drive"):
        d = report["drive"]
        src = f"{d['path']} (sha256 {d['sha256'][:12]}…), " if d.get("path") else ""
        lines.append(f"  drive       {src}RMS {d['rms_m']:.4g} m, peak {d['peak_m']:.4g} m: "
                     f"played in place of the motion's displacement reference (of the ground "
                     f"part of the table's command where it follows a computed support)")
    if report.get("table_control"):
        lines.append("  table ctrl  " + table_control_line(report["table_control"]))
    if report.get("table_fidelity"):
        tf = report["table_fidelity"]
        a, sr = tf["vs_table_target"], tf["spectrum_ratio"]
        b = tf.get("vs_target_motion")
        vs_motion = f", {b['rms_error_pct']:.2f} % vs the target motion" if b else ""
        lines.append(f"  table       over {tf['band_hz'][0]:g}-{tf['band_hz'][1]:g} Hz: acceleration "
                     f"RMS err {a['rms_error_pct']:.2f} % (peak {a['peak_error_pct']:+.2f} %, "
                     f"delay {a['delay_ms']:.2f} ms) vs {tf.get('target', 'its reference')}"
                     f"{vs_motion}; 5 %-damped spectrum ratio {sr['min']:.3f}-{sr['max']:.3f}")
    if report["accuracy"]:
        tgt = report.get("accuracy_vs_target_motion", {})
        lines.append("  accuracy    output            RMS err %  peak err %   (vs target-motion ref: RMS %)")
        for name, v in report["accuracy"].items():
            extra = f"   {tgt[name]['rms_error_pct']:10.2f}" if name in tgt else ""
            lines.append(f"              {name:<17} {v['rms_error_pct']:9.2f}  {v['peak_error_pct']:10.2f}{extra}")
    if report["peaks"]:
        lines.append("  peaks       " + ", ".join(f"{k} {v:.4g}" for k, v in report["peaks"].items()))
    if report["limits"]:
        lines.append("  limits      actuator     stroke m (cap)      velocity m/s (cap)   force N (cap)")
        for name, v in report["limits"].items():
            s, vel, f = v["stroke"], v["velocity"], v["force"]
            lines.append(f"              {name:<12} {s[0]:.4f} ({s[1]:.3g})  {vel[0]:10.4f} ({vel[1]:.3g})"
                         f"  {f[0]:10.1f} ({f[1]:.4g})")
    for key, title in (("benchmark", "benchmark  "), ("criteria", "criteria   ")):
        if report.get(key):
            lines.append(f"  {title} " + ", ".join(f"{k} {v:.4g}" for k, v in report[key].items()
                                                    if isinstance(v, (int, float))))
    return "\n".join(lines)
