"""`skelcli fk`: ``report.fk_report`` → ``FKReport``; ``render`` (table, JSON, CSV, npy) and
``decompose`` (TRS / Euler) format it.

May import: the model layer, ``skelcli.output``; no other command.
"""
