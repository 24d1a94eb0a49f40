"""Statistics of paired seeds: intervals, exact tests, censored settling, multiplicity."""
