"""Analysis of run records: training-outcome statistics (well / poorly trained / failed, mean ±
sd), the A-vs-B comparison, the cutoff study's table, the study report and every figure of the
paper. It reads records and tables only; it trains nothing.

Modules: ``stats`` (outcome statistics per size, pooled or per cutoff, with the tests),
``significance`` (Welch, Fisher exact, bootstrap intervals, from scipy), ``networks`` (networks
A and B, the exemplary run), ``compare`` (network A vs B), ``cutoff_study`` (accuracy, trace,
a_max and squeezing against the cutoff), ``report`` (tables, figures and report.html of a study),
``report_tables`` (the page's tables: human columns, blank cells), ``report_sections`` (compare
and noise results, the footer), ``style`` (one colour per kind in every figure),
``study_figures`` (Fig. 1d, 3a-c), ``training_figures`` (Fig. 2a-e), ``noise_figures``
(Fig. 4a-b), ``enob_distribution`` (near-ideal ENOB over networks and noise seeds).
"""

from hybridcv.analysis.compare import format_table, network_summary
from hybridcv.analysis.cutoff_study import cutoff_figure, format_summary, study_rows, summarize
from hybridcv.analysis.networks import NETWORK_A, NETWORK_B, exemplary_run
from hybridcv.analysis.report import write_report
from hybridcv.analysis.significance import bootstrap_ci, fisher_test, welch_test
from hybridcv.analysis.stats import (
    PER_CUTOFF,
    POOLED,
    classify,
    compare_matched,
    kind_tests,
    outcome_summary,
    overall_stats,
    size_stats,
    stats_markdown,
)
from hybridcv.analysis.style import KIND_COLORS

__all__ = ["KIND_COLORS", "NETWORK_A", "NETWORK_B", "PER_CUTOFF", "POOLED", "bootstrap_ci",
           "classify", "compare_matched", "cutoff_figure", "exemplary_run", "fisher_test",
           "format_summary", "format_table", "kind_tests", "network_summary", "outcome_summary",
           "overall_stats", "size_stats", "stats_markdown", "study_rows", "summarize",
           "welch_test", "write_report"]
