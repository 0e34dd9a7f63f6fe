"""Evaluation reports from batch records: the score tables, CSV / Markdown files and run comparisons (tables.py),
and the figures and Markdown page of a report (figures.py)."""
