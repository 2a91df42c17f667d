"""`skelcli tree`: ``report.tree_report`` → ``TreeReport``; ``render`` prints it (text, JSON).

May import: the model layer, ``skelcli.output``; no other command.
"""
