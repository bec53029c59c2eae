"""Analysis of run records: training-outcome statistics (well / poorly trained / failed, mean ±
sd), the A-vs-B comparison, the cutoff study's table, the study report and every figure of the
paper. It reads records and tables only; it trains nothing.

Modules: ``stats`` (outcome statistics per size), ``compare`` (network A vs B), ``cutoff_study``
(accuracy, trace, a_max and squeezing against the cutoff), ``report`` (tables, figures and
report.html of a study), ``study_figures`` (Fig. 1d, 3a-c), ``training_figures`` (Fig. 2a-e),
``noise_figures`` (Fig. 4a-b).
"""

from hybridcv.analysis.compare import format_table, network_summary
from hybridcv.analysis.cutoff_study import cutoff_figure, format_summary, study_rows, summarize
from hybridcv.analysis.report import write_report
from hybridcv.analysis.stats import (
    classify,
    compare_matched,
    outcome_summary,
    overall_stats,
    size_stats,
    stats_markdown,
)

__all__ = ["classify", "compare_matched", "cutoff_figure", "format_summary", "format_table",
           "network_summary", "outcome_summary", "overall_stats", "size_stats",
           "stats_markdown", "study_rows", "summarize", "write_report"]
