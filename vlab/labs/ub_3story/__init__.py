"""ub-3story: unified force-based real-time dynamic hybrid simulation (seed 000).

A lab file of the shake-table kind (``lab.toml``, ``partition.type = "unified"``) plus
the seed's own analysis (:class:`UbAnalysis`, :mod:`.seed_analysis`).

The whole structure is a 3-storey linear shear building (LABS.md, ub-3story);
the middle storey is built on a small shake table with a hydraulic actuator
at its top, the base storey and the top storey are computed
(:mod:`vlab.hybrid.unified`). Mass splitting ``alpha_m`` and load splitting
``alpha_l``, ``alpha_p`` decide who applies what: the five cases of the seed's
proof-of-concept are ``--set partition.alpha_m=… --set partition.alpha_l=… --set
partition.alpha_p=…`` with
(0.77, 0, 0), (0, 0.5, 0.5), (0, 1, 1), (0, 0, 0), (0, 1, 0).

Storey and hardware parameters are a documented *(choice)* at pilot scale:

* every storey 50 kg, 5·10⁴ N/m, 350 N·s/m (modes 2.24, 6.28, 9.07 Hz with
  4.9, 13.8, 19.9 % damping: all three inside the seed's 1–10 Hz plot; the
  seed's peak amplitude ≈ 8 suggests a model at least this damped — with
  ζ₁ ≈ 2 % every 0.1 ms of loading-system timing error costs several % of
  response);
* a 100 kg platform on a 25 kN table actuator (1.2·10⁻³ m², 21 MPa, ±0.15 m,
  oil column 2.7·10⁷ N/m) in displacement control: P on the LVDT, velocity
  and spool-lag (``τ_v ẍ``) feed-forward of the reference, ΔP stabilisation
  (``table.control = pid``, the default), or three-variable control tuned at
  commissioning on the table identified with the storey on (``tvc``; it halves
  the unfiltered acceleration error but not the error over the motion's band,
  so PID stays the default);
* a 3.15 kN actuator (1.5·10⁻⁴ m², ±0.15 m, oil column 2.5·10⁶ N/m) on a
  reaction frame, its 2 kg ram pushing on the specimen's floor through a
  2·10⁴ N/m series spring (dynamic force control, the default) or a
  5·10⁷ N/m load cell (force and effective-force control);
* the reduced-mass specimen carries ``1 − alpha_m`` of the file's floor
  mass (11.5 kg in case 1; :meth:`UbAnalysis.physical_model`); the storey's columns
  are instrumented for shear (the restoring force the base needs).

The test's ground motion is the record high-passed at ``table.highpass_hz``
(the part a table of finite stroke can reproduce, :func:`test_motion`); the
base substructure, the table's displacement reference and the reference
simulation all use it, ``reference_target`` keeps the raw record.

Computational side: base storey and top substructure (the lab file's
``[substructure]``; ``partition.top_model`` = full, guyan or modal with
``partition.top_reduced_dofs`` retained DOFs) integrated explicitly at the
loop rate, the top driven by the experimental floor's displacement and
velocity (``partition.top_coupling``). Compensation (seed 000):
``actuator.control`` = ``series-spring`` (displacement control through a
series spring with displacement feedback), ``effective-force`` (force loop
with natural-velocity-feedback compensation) or ``force`` (the same loop
without it); ``--compensator`` = ``none`` (default), ``smith`` (Smith
predictor), ``cross`` (cross-compensation of the table's and the actuator's
delays, ``cross.mode``) or any of the library's, given the loop models and
the delays identified on the virtual set-up before the test
(:func:`identify_channels`).
"""

from __future__ import annotations

from .analysis import (FRF_MOTION, acceleration_frf, frequency_response_figures,
                       plot_frequency_responses, seed_comparison, whole_structure_frf)
from .seed_analysis import (IDENTIFICATION_S, UbAnalysis, UnifiedSmith, channel_delays,
                            identification_run, identify_channels, model_delays,
                            table_closed_loop_tf, velocity_feedback_test)

__all__ = ["FRF_MOTION", "acceleration_frf", "frequency_response_figures",
           "plot_frequency_responses", "seed_comparison", "whole_structure_frf", "UbAnalysis", "UnifiedSmith", "preset", "identify_channels", "channel_delays",
           "model_delays", "identification_run", "velocity_feedback_test",
           "table_closed_loop_tf", "IDENTIFICATION_S"]


def preset():
    """The ub-3story :class:`~vlab.labs.Preset`: its lab file (``lab.toml``, the shake-table kind)."""
    from vlab.labfile import load_lab_file
    from vlab.labs import shipped_lab_file
    return load_lab_file(shipped_lab_file("ub-3story"))
