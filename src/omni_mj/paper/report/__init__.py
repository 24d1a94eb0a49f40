"""REPORT.md: the paper's claims on single runs with noise floors, their verdicts and reasons."""
