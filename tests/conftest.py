"""Suite-wide settings: hypothesis derandomised in CI, with no wall-clock deadline."""

import os

from hypothesis import settings

# In CI (any value of CI but 0/false/no): the same examples on every run (derandomize), and no
# per-example deadline: how fast an example runs on a loaded runner is a benchmark's business
# (benchmarks/), not a test's. Locally hypothesis keeps its random search.
settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
if os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no"):
    settings.load_profile("ci")
