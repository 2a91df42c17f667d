"""`skelcli fk`: ``report.fk_report`` → ``FKReport``; ``render`` (table, JSON, CSV, npy) and
``decompose`` (TRS / Euler) format it."""
