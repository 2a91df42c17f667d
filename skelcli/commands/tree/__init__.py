"""`skelcli tree`: ``report.tree_report`` → ``TreeReport``; ``render`` prints it (text, JSON)."""
