"""Names vulture cannot see used: `vulture skelcli .ci/vulture_whitelist.py --min-confidence 80`."""

# skelcli/cli/__init__.py: click passes --debug to the group's callback; the error handler reads it
# from the root context's params (clikit._debug), so the parameter itself stays unread
debug  # noqa: B018, F821
