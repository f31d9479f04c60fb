"""The paper-reproduction report (``elgen paper``): Section III-B's Tables II-IV and figures next to the
published values, the dopri5 comparison, Simulations 1-3, Simulation 2's gain design, and the account of
the differences. See docs/paper-report.md."""
from .build import PaperReport, build_report, default_specs_dir
from .published import Published, load_published

__all__ = ["build_report", "PaperReport", "default_specs_dir", "load_published", "Published"]
