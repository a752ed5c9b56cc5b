"""flexjoint analysis: a recorded run as arrays (run_data.py), its numbers (run_analysis.py), the report
(report.py, report_figures.py, templates/report.md.in), the sampling-time study and simulations as bags."""
